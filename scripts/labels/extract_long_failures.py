# Stuck vs circling (GUIDE.md): the failures of the shipped set whose path is at least 100 units
# long, without their labels, in the trajectory schema (episode = the set's episode number;
# label-sheets renumbers and shuffles them). Chosen from the trajectories alone (no label is read).
import numpy as np
import pyarrow as pa, pyarrow.parquet as pq, pyarrow.compute as pc
d = pq.read_table('data/reference/labels/episodes.parquet')
ep, x, y = (d[c].to_numpy() for c in ('episode', 'x', 'y'))
keep = []
for e in np.unique(ep):
    m = ep == e
    path = np.hypot(np.diff(x[m]), np.diff(y[m])).sum()
    if m.sum() == 203 and path >= 100:  # 202 steps without reaching the goal
        keep.append(int(e))
sub = d.filter(pc.is_in(d['episode'], pa.array(keep, pa.int64())))
sub = sub.select(['update', 'episode', 't', 'x', 'y', 'heading', 'action', 'reward'])
pq.write_table(sub, 'labelling/long-failures-input.parquet', compression='none')
print(len(keep), 'episodes', sub.num_rows, 'rows')
