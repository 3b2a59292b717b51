# Stuck vs circling (GUIDE.md): how many labelled failures follow a ring. The measure, per episode:
# the longest one-way sweep around the arena centre made of consecutive forward moves that each
# start at least 60 units from the centre and run within 60 degrees of the tangent (|sin| of the
# angle between the move and the radius >= 0.5); steps that do not move neither extend nor break
# it. In units of pi; "follows a ring" = at least 0.75 (about half a lap: the S-then-W-wall arcs
# judged borderline by eye measure 0.8-0.86). On the 64 failures with a path of >= 100 units it
# agreed with a blind look (ring or not) on 61 (labelling/long-failures/judgement.csv).
# Usage: python ring_arc.py [labels.csv]   (default: the shipped labels)
import csv, sys
import numpy as np
import pyarrow.parquet as pq
L = 'data/reference/labels/'
labels = {int(r['episode']): r['class'] for r in csv.DictReader(open(sys.argv[1] if len(sys.argv) > 1 else L + 'labels.csv'))}
d = pq.read_table(L + 'episodes.parquet').sort_by([('episode', 'ascending'), ('t', 'ascending')])
ep, x, y = (d[c].to_numpy() for c in ('episode', 'x', 'y'))

def wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi

def ring_arc(x, y):
    best = arc = 0.0
    for k in range(1, len(x)):
        dx, dy = x[k] - x[k - 1], y[k] - y[k - 1]
        if dx == 0 and dy == 0:
            continue
        radial = np.arctan2(y[k - 1] - 150, x[k - 1] - 150)
        tangential = abs(np.sin(np.arctan2(dy, dx) - radial)) >= 0.5
        if tangential and np.hypot(x[k - 1] - 150, y[k - 1] - 150) >= 60:
            step = wrap(np.arctan2(y[k] - 150, x[k] - 150) - radial)
            arc = arc + step if arc * step >= 0 else step
            best = max(best, abs(arc))
        else:
            arc = 0.0
    return best / np.pi

counts = {}
for e in np.unique(ep):
    m = ep == e
    if m.sum() != 203 or e not in labels:  # successes end before 202 steps
        continue
    path = np.hypot(np.diff(x[m]), np.diff(y[m])).sum()
    ring = ring_arc(x[m], y[m]) >= 0.75
    key = (labels[e], 'path >= 100' if path >= 100 else 'path < 100', 'ring' if ring else 'no ring')
    counts[key] = counts.get(key, 0) + 1
for k in sorted(counts):
    print(*k, counts[k], sep='\t')
