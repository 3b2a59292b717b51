# Second pass: the ambiguous episodes of the shipped set, without their labels, in the trajectory
# schema (episode = the set's episode number; label-sheets renumbers and shuffles them).
import csv
import pyarrow as pa, pyarrow.parquet as pq, pyarrow.compute as pc
rows = list(csv.DictReader(open('data/reference/labels/labels.csv')))
amb = [int(r['episode']) for r in rows if r['note'].startswith('ambiguous')]
d = pq.read_table('data/reference/labels/episodes.parquet')
sub = d.filter(pc.is_in(d['episode'], pa.array(amb, pa.int64())))
sub = sub.select(['update', 'episode', 't', 'x', 'y', 'heading', 'action', 'reward'])
schema = pa.schema([f for f in d.schema if f.name in sub.column_names])
sub = sub.cast(pa.schema([schema.field(n) for n in sub.column_names]))
pq.write_table(sub, 'labelling/second-pass-input.parquet', compression='none')
print(len(amb), 'episodes', sub.num_rows, 'rows', sub.schema)
