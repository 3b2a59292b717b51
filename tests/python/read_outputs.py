"""Outputs load directly in polars and pandas: run a tiny pipeline, then read its manifests and
tables from Python and check them against what the store's metadata says.

Usage: python tests/python/read_outputs.py PATH/TO/mwm-pipe
"""
import json
import pathlib
import subprocess
import sys
import tempfile

import pandas as pd
import polars as pl
import pyarrow.parquet as pq

PIPELINE = """name: pytiny
matrix:
  seed: {range: [0, 2]}
  aux: [none, faced_wall]
defaults:
  train: {envs: 20, minibatches: 4, total_steps: 3200, variant: north_poster}
stages:
  train:
    kind: train
    foreach: [seed, aux]
    params: {seed: '${seed}', aux: '${aux}'}
  checkpoints:
    kind: checkpoint
    foreach: [seed, aux]
    inputs: [train]
    params: {updates: [0, 9]}
"""

passed, failed = 0, 0


def check(name, fn):
    global passed, failed
    try:
        fn()
        passed += 1
        print(f"ok   {name}")
    except Exception as e:  # noqa: BLE001 - report every failure, keep going
        failed += 1
        print(f"FAIL {name}: {e!r}")


def main():
    binary = sys.argv[1]
    with tempfile.TemporaryDirectory() as d:
        d = pathlib.Path(d)
        (d / "p.yaml").write_text(PIPELINE)
        subprocess.run(
            [binary, "--data", str(d / "data"), "--reports", str(d / "reports"), "run", str(d / "p.yaml"), "--quiet"],
            check=True,
        )
        runs = d / "data" / "runs" / "pytiny"

        def polars_whole_stage():
            m = pl.read_parquet(runs / "train.parquet")
            assert m.height == 4 and set(m["aux"]) == {"none", "faced_wall"}
            assert m.schema["seed"] == pl.Int64 and m.schema["aux"] == pl.String, m.schema
            curves = pl.read_parquet(m["curve_path"].to_list(), include_file_paths="curve_path").join(m, on="curve_path")
            assert curves.height == 4 * 10, curves.height
            assert curves.group_by("instance").agg(pl.col("env_steps").max())["env_steps"].to_list() == [3200] * 4
            for row in m.iter_rows(named=True):
                meta = json.loads((pathlib.Path(row["dir"]) / "meta.json").read_text())
                rows = {t["name"]: t["rows"] for t in meta["tables"]}
                assert pl.read_parquet(row["episodes_path"]).height == rows["episodes.parquet"]
                assert meta["seed"] == row["seed"]

        def pandas_tables():
            m = pd.read_parquet(runs / "checkpoints.parquet")
            assert list(m["seed"]) == [0, 0, 1, 1] and str(m["seed"].dtype) == "int64", m.dtypes
            ck = pd.read_parquet(m["checkpoints_path"][0])
            assert sorted(ck["update"].unique()) == [0, 9]
            for shape, values in zip(ck["shape"], ck["values"]):
                n = 1
                for s in shape:
                    n *= int(s)
                assert len(values) == n

        def pyarrow_metadata():
            m = pl.read_parquet(runs / "train.parquet")
            meta = pq.read_metadata(m["curve_path"][0]).metadata
            assert meta[b"mwm_pipe.table"] == b"curve"
            assert meta[b"param.variant"] == b"north_poster"
            assert meta[b"seed"] in (b"0", b"1")

        check("polars reads a whole stage through its manifest", polars_whole_stage)
        check("pandas reads manifests and list columns", pandas_tables)
        check("pyarrow sees provenance metadata", pyarrow_metadata)
    print(f"python: {passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
