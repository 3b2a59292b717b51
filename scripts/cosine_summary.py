"""Gradient cosines of several gradient-cosine store entries: per agent, pooled, and across agents.

Per entry (one agent, one tp_targets mode) and pooled over the entries of each (task, tp_targets):
the mean of the per-batch cosines with the Student-t 95 % interval of the mean, as the stage's
summary table and the paper's Fig. 11 pool them (every batch an independent value). Batches of one
agent at one checkpoint share its weights and run back to back, so they are not independent; two
coarser units follow: the (agent, checkpoint) cells' means (df = cells − 1) and the agents' means
(df = agents − 1). With both tp_targets modes for the same agents, the paired difference true −
zero over the cells (the rollouts, and so the RL gradients, are the same in both modes).

Usage: python scripts/cosine_summary.py STORE/gradient-cosine/KEY [KEY_DIR …]
"""
import json
import pathlib
import sys

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
from scipy import stats


def interval(values):
    v = np.asarray(values, dtype=float)
    m = v.mean()
    if v.size < 2:
        return m, float("nan"), float("nan")
    lo, hi = stats.t.interval(0.95, v.size - 1, loc=m, scale=stats.sem(v))
    return m, lo, hi


def fmt(m, lo, hi):
    return f"{m:+.3f} [{lo:+.3f}, {hi:+.3f}]"


def load(entry):
    meta = json.loads((entry / "meta.json").read_text())
    cos = pq.read_table(entry / "cosines.parquet").to_pandas()
    cos["mode"] = meta["params"].get("tp_targets", "?")
    cos["agent"] = meta["inputs"][0][0] if meta["inputs"] else meta["instance"]
    cos["instance"] = meta["instance"]
    return cos


def main():
    entries = [pathlib.Path(a) for a in sys.argv[1:]]
    if not entries:
        sys.exit(__doc__)
    df = pd.concat([load(e) for e in entries], ignore_index=True)
    for (inst, task, mode), rows in df.groupby(["instance", "task", "mode"]):
        print(f"{inst:40s} {task:20s} {mode:5s} n={len(rows):4d} {fmt(*interval(rows['cosine']))}")
    print()
    print(f"{'task':20s} {'mode':5s} agents  pooled batches (n)            cells (n)                  agents")
    for (task, mode), rows in df.groupby(["task", "mode"]):
        cells = rows.groupby(["agent", "update"])["cosine"].mean()
        agents = rows.groupby("agent")["cosine"].mean()
        print(f"{task:20s} {mode:5s} {agents.size:6d}  {fmt(*interval(rows['cosine']))} ({len(rows)})  "
              f"{fmt(*interval(cells))} ({cells.size})  {fmt(*interval(agents))}")
    for task, rows in df.groupby("task"):
        cells = rows.groupby(["mode", "agent", "update"])["cosine"].mean().unstack("mode")
        if {"zero", "true"} <= set(cells.columns):
            d = (cells["true"] - cells["zero"]).dropna()
            p = stats.ttest_1samp(d, 0.0).pvalue if d.size > 1 else float("nan")
            print(f"{task:20s} true − zero over {d.size} cells: {fmt(*interval(d))}  p = {p:.3f}")


if __name__ == "__main__":
    main()
