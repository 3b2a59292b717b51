# Cuts a rollout-collect trajectories table to its late checkpoints (600, 1000, 1500) as one table
# `tool classify` reads: episode = update * 1000 + episode, so every (episode, t) is unique.
# Usage: python late_episodes.py IN.parquet OUT.parquet
import sys
import polars as pl
src, out = sys.argv[1], sys.argv[2]
d = pl.read_parquet(src).filter(pl.col('update').is_in([600, 1000, 1500]))
d = d.with_columns((pl.col('update').cast(pl.Int64) * 1000 + pl.col('episode')).alias('episode'))
d.select(['episode', 't', 'x', 'y', 'heading', 'action', 'reward']).write_parquet(out)
print(out, d.filter(pl.col('t') == 0).height, 'episodes')
