# Writes the labels given on a pooled blind sheet set (blind_sheet_input.py, then label-sheets) back
# to each batch's labels.csv. Usage: python blind_labels_to_batches.py BLIND_DIR BATCH_DIR...
import sys, csv
import polars as pl
blind, dirs = sys.argv[1], sys.argv[2:]
s = pl.read_parquet(f'{blind}/episodes.parquet').filter(pl.col('t') == 0)
src = dict(zip(s['episode'].to_list(), s['source_episode'].to_list()))
per = {k: {} for k in range(len(dirs))}
for r in csv.DictReader(open(f'{blind}/labels.csv')):
    e = src[int(r['episode'])]
    per[e // 1000][e % 1000] = (r['class'], r['note'].replace(',', ';'))
for k, d in enumerate(dirs):
    n = pl.read_parquet(f'{d}/episodes.parquet').filter(pl.col('t') == 0).height
    assert sorted(per[k]) == list(range(n)), d
    with open(f'{d}/labels.csv', 'w') as f:
        f.write('episode,class,note\n')
        for e in range(n):
            f.write(f'{e},{per[k][e][0]},{per[k][e][1]}\n')
    print(d, n, 'labels')
