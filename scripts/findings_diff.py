"""The rows whose verdict differs between two findings tables (e.g. the reduced study at n = 3 and
the full one at n = 10), as a Markdown page on standard output.

Usage: python scripts/findings_diff.py A.parquet B.parquet [LABEL_A LABEL_B]
  A, B: `findings.parquet` of two findings-stage entries (their paths are in
  <data>/runs/<pipeline>/findings.parquet, column findings_path). Needs pandas and pyarrow.
"""
import sys

import pandas as pd


def main():
    a, b = pd.read_parquet(sys.argv[1]), pd.read_parquet(sys.argv[2])
    la, lb = (sys.argv[3], sys.argv[4]) if len(sys.argv) > 4 else ("A", "B")
    key = ["section", "claim"]
    m = a.merge(b, on=key, how="outer", suffixes=("_a", "_b"), indicator=True)
    counted = m[(m.counted_a.fillna(False)) | (m.counted_b.fillna(False))]
    print(f"# Findings: {la} against {lb}\n")
    print("Written by scripts/findings_diff.py from the two findings tables; do not edit by hand.\n")
    for label, col in [(la, "verdict_a"), (lb, "verdict_b")]:
        t = counted[col].value_counts()
        print(f"- {label}: " + ", ".join(f"{t.get(v, 0)} {v}" for v in
              ["confirmed", "consistent", "inconclusive", "contradicted", "no data"]))
    changed = counted[counted.verdict_a != counted.verdict_b]
    print(f"\n{len(changed)} of {len(counted)} counted rows changed verdict.\n")
    if len(changed):
        print(f"| § | claim | {la} | {lb} | ours at {la} | ours at {lb} |")
        print("|---|---|---|---|---|---|")
        for _, r in changed.iterrows():
            cells = [r.section, r.claim, r.verdict_a, r.verdict_b, r.ours_a, r.ours_b]
            print("| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |")


if __name__ == "__main__":
    main()
