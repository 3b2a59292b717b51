#!/usr/bin/env python3
"""Summarises scripts/bench-trainer.sh's lines as README "Speed" reports them: per configuration
the old and new builds' median and best, the ratio of medians, of bests, and the paired ratio (the
median over runs of new / old of the two adjacent runs, less sensitive to the machine's drift).

    python3 scripts/bench_summary.py runs.txt [more.txt …]
"""
import collections
import statistics as st
import sys

rates = collections.defaultdict(list)
for path in sys.argv[1:]:
    for n, line in enumerate(open(path), 1):
        parts = line.split()
        if len(parts) != 3 or parts[1] not in ("old", "new"):
            sys.exit(f"{path}:{n}: expected `configuration old|new rate`, got {line.strip()!r}")
        rates[(parts[0], parts[1])].append(float(parts[2]))
print("| configuration | runs | old median / best | new median / best | ratio of medians / of bests / paired |")
print("|---|---|---|---|---|")
for config in dict.fromkeys(c for c, _ in rates):
    old, new = rates[(config, "old")], rates[(config, "new")]
    if not old or not new:
        continue
    paired = st.median(b / a for a, b in zip(old, new))
    print(
        f"| {config} | {len(old)} + {len(new)} | {st.median(old) / 1e3:,.1f}k / {max(old) / 1e3:,.1f}k "
        f"| {st.median(new) / 1e3:,.1f}k / {max(new) / 1e3:,.1f}k "
        f"| {st.median(new) / st.median(old):.2f}× / {max(new) / max(old):.2f}× / {paired:.2f}× |"
    )
