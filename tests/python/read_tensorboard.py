"""TensorBoard reads the event files `run --tensorboard DIR` writes while training: run a tiny
pipeline with them, read every file with the `tensorboard` package's own loader, and check the
scalars against the stored episodes table, and that a run without them stores the same bytes.

Usage: python tests/python/read_tensorboard.py PATH/TO/mwm-pipe
"""
import pathlib
import subprocess
import sys
import tempfile

import polars as pl
from tensorboard.backend.event_processing.event_file_loader import EventFileLoader
from tensorboard.util import tensor_util

PIPELINE = """name: tbtiny
matrix:
  aux: [none, faced_wall]
defaults:
  train: {envs: 20, minibatches: 4, total_steps: 6400, variant: north_poster}
stages:
  train:
    kind: train
    foreach: [aux]
    params: {aux: '${aux}'}
"""


def scalars(run_dir):
    """tag -> [(step, value)] over every event file of one run folder."""
    out = {}
    files = sorted(run_dir.glob("events.out.tfevents.*"))
    assert files, f"no event file in {run_dir}"
    for f in files:
        for event in EventFileLoader(str(f)).Load():
            for v in event.summary.value:
                # The loader migrates simple_value scalars to scalar tensors, as TensorBoard shows them.
                value = (float(tensor_util.make_ndarray(v.tensor)) if v.HasField("tensor")
                         else v.simple_value)
                out.setdefault(v.tag, []).append((event.step, value))
    return out


def main():
    binary = sys.argv[1]
    with tempfile.TemporaryDirectory() as d:
        d = pathlib.Path(d)
        (d / "tb.yaml").write_text(PIPELINE)
        tb = d / "tb"
        subprocess.run(
            [binary, "--data", str(d / "data"), "--reports", str(d / "reports"), "run",
             str(d / "tb.yaml"), "--quiet", "--tensorboard", str(tb)],
            check=True,
        )
        manifest = pl.read_parquet(d / "data/runs/tbtiny/train.parquet")
        runs = sorted(p for p in tb.iterdir() if p.is_dir())
        assert len(runs) == 2, runs
        passed = 1
        for row in manifest.iter_rows(named=True):
            name = row["instance"].replace("[", "_").replace("]", "_")
            s = scalars(tb / name)
            episodes = pl.read_parquet(row["episodes_path"])
            lengths = s["charts/episodic_length"]
            assert len(lengths) == episodes.height, (len(lengths), episodes.height)
            assert [st for st, _ in lengths] == episodes["env_step"].to_list()
            assert [v for _, v in lengths] == [float(x) for x in episodes["length"].to_list()]
            updates = 6400 // 320
            for tag in ["losses/value_loss", "losses/policy_loss", "losses/entropy",
                        "losses/auxiliary_loss", "losses/approx_kl", "losses/clipfrac"]:
                assert len(s[tag]) == updates, (tag, len(s[tag]))
            aux = s["losses/auxiliary_loss"]
            if row["aux"] == "none":
                assert all(v == 0.0 for _, v in aux), aux[:3]
            else:
                assert any(v > 0.0 for _, v in aux), aux[:3]
            passed += 1
            # Logging is a side output: the same run without it stores the same tables.
            plain = d / "plain"
            if not plain.exists():
                subprocess.run(
                    [binary, "--data", str(plain), "--reports", str(d / "reports2"), "run",
                     str(d / "tb.yaml"), "--quiet"],
                    check=True,
                )
            twin = pl.read_parquet(plain / "runs/tbtiny/train.parquet")
            other = twin.filter(pl.col("instance") == row["instance"]).row(0, named=True)
            assert other["key"] == row["key"]
            for table in ["curve", "episodes", "checkpoints", "obs_rms"]:
                a = pathlib.Path(row[f"{table}_path"]).read_bytes()
                b = pathlib.Path(other[f"{table}_path"]).read_bytes()
                assert a == b, table
            passed += 1
    print(f"{passed} passed, 0 failed")


if __name__ == "__main__":
    main()
