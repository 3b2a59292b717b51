"""Recomputes three rows of the findings page from the report stages' Parquet tables with
pandas and scipy, independently of src/analysis/findings.rs, and prints both.

Usage: python scripts/findings_recompute.py DATA_DIR [PIPELINE]
  DATA_DIR: the `--data` folder of the run (its runs/<pipeline>/*.parquet manifests list the
  tables); PIPELINE defaults to `paper`. Needs pandas, pyarrow and scipy.

Rows: §K.4 "FW vs control, late (2.9e6)" (Student t on performance_agents), §K.1 "North Poster:
final episode length" (t interval on curve_agents' last points) and §K.7 "QP: spatial score at
≈2.4e6 steps" (t interval on representation_agents at each agent's checkpoint nearest 2.4e6).
Exit 1 if a recomputed number differs from the page's beyond its printed rounding.
"""
import pathlib
import sys

import numpy as np
import pandas as pd
from scipy import stats


def manifest(data, pipeline, stage):
    return pd.read_parquet(pathlib.Path(data) / "runs" / pipeline / f"{stage}.parquet")


def report_table(data, pipeline, stage, table, batch=None):
    m = manifest(data, pipeline, stage)
    if batch is not None:
        m = m[m["batch"].astype(str) == str(batch)]
    return pd.read_parquet(m[f"{table}_path"].iloc[0])


def t_interval(v):
    v = np.asarray(v, dtype=float)
    half = stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / np.sqrt(len(v))
    return v.mean(), v.mean() - half, v.mean() + half


def main():
    data = sys.argv[1]
    pipeline = sys.argv[2] if len(sys.argv) > 2 else "paper"
    findings = pd.read_parquet(manifest(data, pipeline, "findings")["findings_path"].iloc[0])
    page = findings.set_index("claim")
    bad = 0

    def show(claim, ours):
        nonlocal bad
        row = page.loc[claim]
        print(f"{claim}\n  page:       {row['ours']}  [{row['verdict']}]\n  recomputed: {ours}")
        if ours not in row["ours"]:
            bad += 1
            print("  MISMATCH")

    p = report_table(data, pipeline, "report", "performance_agents", batch=1600)
    late = p[p.phase == "late"]
    fw, control = late[late.group == "FW"].length, late[late.group == "Control"].length
    t = stats.ttest_ind(fw, control)
    d = fw.mean() - control.mean()
    se = d / t.statistic
    half = stats.t.ppf(0.975, len(fw) + len(control) - 2) * abs(se)
    show(
        "FW vs control, late (2.9e6)",
        f"Δ = {d:+.1f} (95 % CI {d - half:+.1f} – {d + half:+.1f})",
    )

    c = report_table(data, pipeline, "variant_report", "curve_agents")
    finals = c[(c.group == "north_poster") & c["last"]].length
    m, lo, hi = t_interval(finals)
    show(
        "North Poster: final episode length at 3e6 steps (§F.1 smoothing)",
        f"{m:.1f} (95 % CI {lo:.1f} – {hi:.1f})",
    )

    r = report_table(data, pipeline, "report", "representation_agents", batch=1600)
    qp = r[r.group == "quadrant_position"].copy()
    qp["d"] = (qp.env_steps.astype("int64") - 2_400_000).abs()
    qp = qp.sort_values(["agent", "d", "env_steps"]).groupby("agent").head(1)
    m, lo, hi = t_interval(qp.spatial_score)
    show("QP: spatial score at ≈2.4e6 steps", f"{m:.3f} (95 % CI {lo:.3f} – {hi:.3f})")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
