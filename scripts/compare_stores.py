"""Compares two stores made by different builds of mwm-pipe, table by table.

    python scripts/compare_stores.py [--by-kind] STORE_A STORE_B

Entries are paired by kind and key. With `--by-kind`, a kind that has exactly one entry in each
store pairs those two whatever their keys (a kind whose code version was bumped on purpose, e.g.
the report after one figure's version changed, gets a new key for the same inputs). Folders whose
names start with `.` (the engine's caches, locks and temporaries) are not outputs and are skipped.

Every Parquet file under each entry (`<kind>/<key>/*.parquet`) must exist in both stores with the
same schema and bitwise-equal values (NaNs included) and the same footer metadata apart from
`mwm_pipe.git` and `mwm_pipe.version` (the build each output records by design); every other file
(figures, captions) must be byte-identical. Prints a summary and exits 1 on any difference.
"""

import hashlib
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

BUILD_KEYS = {b"mwm_pipe.git", b"mwm_pipe.version"}
SKIP = {"meta.json", "index.html"}  # meta.json: timings; index.html: written-at and the path typed


def files(store: Path, by_kind: bool) -> dict:
    found = {}
    for p in store.glob("*/*/**/*"):
        rel = p.relative_to(store)
        if p.is_file() and not any(part.startswith(".") for part in rel.parts) and p.name not in SKIP:
            found[rel.parts] = p
    if by_kind:
        keys = {}
        for parts in found:
            keys.setdefault(parts[0], set()).add(parts[1])
        single = {kind for kind, k in keys.items() if len(k) == 1}
        found = {
            ((parts[0], "*") + parts[2:] if parts[0] in single else parts): p
            for parts, p in found.items()
        }
    return {"/".join(parts): p for parts, p in found.items()}


def same_values(a, b) -> bool:
    if a.schema.remove_metadata() != b.schema.remove_metadata():
        return False
    for name in a.column_names:
        x, y = a[name].combine_chunks(), b[name].combine_chunks()
        if x.type.equals(y.type) and str(x.type) in ("double", "float"):
            xa, ya = x.to_numpy(zero_copy_only=False), y.to_numpy(zero_copy_only=False)
            width = np.uint64 if xa.dtype == np.float64 else np.uint32
            if x.null_count != y.null_count or not np.array_equal(xa.view(width), ya.view(width)):
                return False
        elif not x.equals(y):
            # Lists of floats with NaNs compare unequal under Arrow's equality: compare their bytes.
            if x.to_pylist() != y.to_pylist() and repr(x.to_pylist()) != repr(y.to_pylist()):
                return False
    return True


def main() -> int:
    args = sys.argv[1:]
    by_kind = "--by-kind" in args
    roots = [x for x in args if x != "--by-kind"]
    if len(roots) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    a_root, b_root = Path(roots[0]), Path(roots[1])
    a, b = files(a_root, by_kind), files(b_root, by_kind)
    problems = [f"only in {a_root}: {k}" for k in sorted(a.keys() - b.keys())]
    problems += [f"only in {b_root}: {k}" for k in sorted(b.keys() - a.keys())]
    tables = others = 0
    for k in sorted(a.keys() & b.keys()):
        if k.endswith(".parquet"):
            tables += 1
            fa, fb = pq.ParquetFile(a[k]), pq.ParquetFile(b[k])
            ma = {x: v for x, v in (fa.metadata.metadata or {}).items() if x not in BUILD_KEYS}
            mb = {x: v for x, v in (fb.metadata.metadata or {}).items() if x not in BUILD_KEYS}
            if ma != mb:
                problems.append(f"{k}: metadata differs")
            if not same_values(fa.read(), fb.read()):
                problems.append(f"{k}: values differ")
        else:
            others += 1
            if hashlib.sha256(a[k].read_bytes()).digest() != hashlib.sha256(b[k].read_bytes()).digest():
                problems.append(f"{k}: bytes differ")
    print(f"{tables} tables and {others} other files compared; {len(problems)} differences")
    for p in problems:
        print("  " + p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
