"""Instance time a store holds, by kind: the sum over its entries of finished − started as each
entry's meta.json records them (what the entries cost where and when they were computed, loaded or
not), and the span from the first start to the last finish.

    python scripts/store_times.py DATA_DIR [--width]

--width splits train entries by their `width` param.
"""

import collections
import glob
import json
import sys


def main() -> None:
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    if len(args) != 1:
        sys.exit(__doc__)
    by_width = "--width" in sys.argv
    seconds = collections.defaultdict(float)
    count = collections.Counter()
    first, last = float("inf"), 0.0
    for path in glob.glob(f"{args[0]}/store/*/*/meta.json"):
        with open(path) as f:
            meta = json.load(f)
        start, end = meta.get("started_unix"), meta.get("finished_unix")
        if start is None or end is None:
            continue
        kind = meta["kind"]
        if by_width and kind == "train":
            kind = f"train (width {meta['params'].get('width')})"
        seconds[kind] += end - start
        count[kind] += 1
        first, last = min(first, start), max(last, end)
    for kind in sorted(seconds, key=lambda k: -seconds[k]):
        print(f"{kind:24s} {count[kind]:6d} entries {seconds[kind]:10.0f} s")
    total = sum(seconds.values())
    print(f"{'total':24s} {sum(count.values()):6d} entries {total:10.0f} s of instance time")
    if count:
        print(f"first start to last finish: {last - first:.0f} s")


if __name__ == "__main__":
    main()
