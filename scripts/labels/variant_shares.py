# The strategy shares of late checkpoints (600, 1000, 1500) per maze variant, summed over agents and
# per agent, from `tool classify` outputs named MAZE_sSEED.parquet (docs/strategies.md, §K.1).
# Usage: python variant_shares.py CLASSIFIED_DIR
import sys, glob, re
import polars as pl
rows = []
for f in sorted(glob.glob(f'{sys.argv[1]}/*_s*.parquet')):
    m = re.match(r'.*/(.*)_s(\d+)\.parquet', f)
    d = pl.read_parquet(f).select('episode', 'class')
    rows.append(d.with_columns(maze=pl.lit(m[1]), seed=pl.lit(int(m[2]))))
d = pl.concat(rows)
classes = ['direct', 'uncertain_direct', 'corner_test', 'circling', 'stuck']
for maze in sorted(d['maze'].unique()):
    x = d.filter(pl.col('maze') == maze)
    print(maze, f'{x.height} episodes, {x["seed"].n_unique()} agents:',
          ', '.join(f'{c} {100 * (x["class"] == c).mean():.1f} %' for c in classes))
    per = x.group_by('seed').agg([(pl.col('class') == c).mean().alias(c) for c in classes]).sort('seed')
    for c in classes:
        v = per[c]
        print(f'  {c}: per agent {" ".join(f"{s:.2f}" for s in v)} (min {v.min():.2f}, max {v.max():.2f})')
