# Keeps the episodes of a rollout-collect trajectories table from checkpoints at or after an update,
# with the table's metadata (label-sheets names the source from its param.* entries).
# Usage: python late_checkpoints.py IN.parquet OUT.parquet MIN_UPDATE
import sys
import pyarrow as pa, pyarrow.parquet as pq, pyarrow.compute as pc
src, out, first = sys.argv[1], sys.argv[2], int(sys.argv[3])
meta = {k: v for k, v in (pq.ParquetFile(src).metadata.metadata or {}).items() if k != b'ARROW:schema'}
t = pq.read_table(src)
t = t.filter(pc.greater_equal(t['update'], pa.scalar(first, t['update'].type)))
pq.write_table(t.replace_schema_metadata(meta), out, compression='none')
print(out, t.num_rows, 'rows, updates', sorted(set(t['update'].to_pylist())))
