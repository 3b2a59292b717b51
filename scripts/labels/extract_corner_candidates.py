# Corner test relabel (GUIDE.md): the shipped set's successes labelled direct, uncertain_direct or
# corner_test that come within 90 units of a corner other than the platform's (SE) and other than
# one they start within 100 units of (the revised rule counts a turn within about 80 units of the
# corner), without their labels, in the trajectory schema (episode = the set's episode number).
import csv
import numpy as np
import pyarrow as pa, pyarrow.parquet as pq, pyarrow.compute as pc
L = 'data/reference/labels/'
cls = {int(r['episode']): r['class'] for r in csv.DictReader(open(L + 'labels.csv'))}
d = pq.read_table(L + 'episodes.parquet').sort_by([('episode', 'ascending'), ('t', 'ascending')])
ep, x, y = (d[c].to_numpy() for c in ('episode', 'x', 'y'))
corners = np.array([[0.0, 0.0], [0.0, 300.0], [300.0, 300.0]])
keep = []
for e in np.unique(ep):
    m = ep == e
    if m.sum() >= 203 or cls.get(int(e)) not in ('direct', 'uncertain_direct', 'corner_test'):
        continue
    dist = np.hypot(x[m][:, None] - corners[:, 0], y[m][:, None] - corners[:, 1])
    if any(dist[0, c] >= 100 and dist[:, c].min() <= 90 for c in range(3)):
        keep.append(int(e))
sub = d.filter(pc.is_in(d['episode'], pa.array(keep, pa.int64())))
sub = sub.select(['update', 'episode', 't', 'x', 'y', 'heading', 'action', 'reward'])
pq.write_table(sub, 'labelling/corner-candidates.parquet', compression='none')
print(len(keep), 'episodes')
