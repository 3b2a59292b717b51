# Pools new labelling batches into one trajectory table (episode = 1000*k + batch episode, k = the
# batch's position on the command line) so they can be labelled from one shuffled sheet set without
# knowing how each was drawn; checks that no episode is drawn twice or repeats the shipped set.
# Usage: python blind_sheet_input.py OUT.parquet labelling/batch-5 labelling/batch-6 ...
import sys
import pyarrow as pa, pyarrow.parquet as pq, pyarrow.compute as pc
out, dirs = sys.argv[1], sys.argv[2:]
key = lambda t: set(zip(*(t.filter(pc.equal(t['t'], 0))[c].to_pylist() for c in ('source', 'update', 'source_episode'))))
seen = key(pq.read_table('data/reference/labels/episodes.parquet'))
parts = []
for k, d in enumerate(dirs):
    t = pq.read_table(f'{d}/episodes.parquet')
    ks = key(t)
    assert not ks & seen, f'{d}: {len(ks & seen)} episodes already drawn'
    seen |= ks
    t = t.set_column(t.schema.get_field_index('episode'), t.schema.field('episode'),
                     pc.add(t['episode'], pa.scalar(1000 * k, pa.int64())))
    parts.append(t.select(['update', 'episode', 't', 'x', 'y', 'heading', 'action', 'reward']))
pq.write_table(pa.concat_tables(parts), out, compression='none')
print(sum(p.filter(pc.equal(p['t'], 0)).num_rows for p in parts), 'episodes, all distinct and new')
