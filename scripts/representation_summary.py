"""Agent means of representation-score outputs, per spatial kernel, combining and condition.

Reads every representation-score entry of a data folder's store (e.g. after running
pipelines/representation_kernels.yaml once per choice) and prints, per (kernel, combine) and
condition, the mean and sample SD over agents of the agent spatial and direction scores at the
given env steps, as Markdown tables (docs/representation.md). An agent scored twice with the same
choices (e.g. by two pipelines) counts twice. Then, per choice, how the condition means at 2,401,600
env steps sit against the paper's (REFERENCE_SPEC §K.7): the mean offset and mean |offset| over the
conditions the store has, the largest |offset|, and Spearman's rank correlation with the paper's
ordering.

    python scripts/representation_summary.py DATA [--steps 1600 2401600]   # needs polars, pyarrow, scipy
"""
import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np
import polars as pl
import pyarrow.parquet as pq
from scipy.stats import spearmanr

# §K.7 (Figs. 13-15, batch 1600, agent means at ≈2.4e6 env steps, read off the paper's figures).
PAPER_SPATIAL = {
    "none": 0.425, "goal_distance": 0.49, "angle_distance_e": 0.51, "angle_distance_n": 0.49,
    "angle_distance_e+angle_distance_n": 0.50, "terminal_prediction": 0.47, "left_right_e": 0.515,
    "left_right_n": 0.51, "left_right_e+left_right_n": 0.51, "faced_wall": 0.51,
    "quadrant_position": 0.56, "faced_wall+quadrant_position": 0.56, "distance_reward": 0.485,
    "explore_bonus": 0.487,
}
PAPER_DIRECTION = {
    "none": 0.39, "goal_distance": 0.445, "angle_distance_e": 0.53, "angle_distance_n": 0.48,
    "angle_distance_e+angle_distance_n": 0.51, "terminal_prediction": 0.45, "left_right_e": 0.56,
    "left_right_n": 0.50, "left_right_e+left_right_n": 0.59, "faced_wall": 0.54,
    "quadrant_position": 0.50, "faced_wall+quadrant_position": 0.54, "distance_reward": 0.41,
    "explore_bonus": 0.43,
}
LATE = 2401600


def entries(data):
    for meta_path in sorted((Path(data) / "store" / "representation-score").glob("*/meta.json")):
        meta = json.loads(meta_path.read_text())
        table = meta_path.parent / "agent.parquet"
        kv = pq.read_metadata(table).metadata
        kernel = kv.get(b"representation.spatial_kernel", b"exponential \xcf\x83=20").decode()
        combine = meta["params"]["combine"]
        yield {
            "kernel": kernel,
            "combine": combine,
            # Version 1 of the stage had one `combine` for both maps.
            "direction_combine": meta["params"].get("direction_combine", combine),
            "aux": kv[b"param.aux"].decode(),
            "seed": int(kv[b"param.seed"]),
            "agent": pl.read_parquet(table),
        }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("data")
    ap.add_argument("--steps", type=int, nargs="+", default=[1600, 2401600])
    args = ap.parse_args()
    groups = defaultdict(lambda: defaultdict(list))
    for e in entries(args.data):
        groups[(e["kernel"], e["combine"], e["direction_combine"])][e["aux"]].append(e)
    for (kernel, combine, direction), by_aux in sorted(groups.items()):
        print(f"\n### {kernel}, spatial maps {combine}, direction maps {direction}\n")
        print("| condition | n | " + " | ".join(f"S @{s} | D @{s}" for s in args.steps) + " |")
        print("|---|---|" + "---|---|" * len(args.steps))
        for aux, agents in sorted(by_aux.items()):
            cells = []
            for s in args.steps:
                for col in ["spatial_score", "direction_score"]:
                    v = np.array(
                        [a["agent"].filter(pl.col("env_steps") == s)[col].item() for a in agents]
                    )
                    sd = v.std(ddof=1) if len(v) > 1 else float("nan")
                    cells.append(f"{v.mean():.3f} ± {sd:.3f}")
            print(f"| {aux} | {len(agents)} | " + " | ".join(cells) + " |")
    print("\n### Against §K.7 at 2,401,600 env steps (condition means of agent means)\n")
    print("| kernel | spatial maps | direction maps | score | conditions | mean offset | mean abs offset | max abs offset | Spearman ρ |")
    print("|---|---|---|---|---|---|---|---|---|")
    for (kernel, combine, direction), by_aux in sorted(groups.items()):
        for col, paper in [("spatial_score", PAPER_SPATIAL), ("direction_score", PAPER_DIRECTION)]:
            conds = [a for a in sorted(by_aux) if a in paper]
            ours = np.array([
                np.mean([a["agent"].filter(pl.col("env_steps") == LATE)[col].item() for a in by_aux[c]])
                for c in conds
            ])
            theirs = np.array([paper[c] for c in conds])
            off = ours - theirs
            rho = spearmanr(ours, theirs).statistic if len(conds) > 2 else float("nan")
            print(
                f"| {kernel} | {combine} | {direction} | {col.split('_')[0]} | {len(conds)} | "
                f"{off.mean():+.3f} | {np.abs(off).mean():.3f} | {np.abs(off).max():.3f} | {rho:.2f} |"
            )


if __name__ == "__main__":
    main()
