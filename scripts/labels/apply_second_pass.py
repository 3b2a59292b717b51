# Applies the blind second pass to the shipped set: data/reference/labels/second-pass.csv keeps both
# passes and the decision; labels.csv gets the decided class and "; second pass: X" in the note.
# One-shot (it appends to the notes): run once after labelling labelling/second-pass/labels.csv and
# writing the decisions on disagreements to labelling/adjudicate.txt (sample#,class,reason).
import csv
import polars as pl
L = 'data/reference/labels/'
sample = pl.read_parquet('labelling/second-pass/episodes.parquet').filter(pl.col('t') == 0)
to_set = dict(zip(sample['episode'].to_list(), sample['source_episode'].to_list()))
second = {to_set[int(r['episode'])]: r for r in csv.DictReader(open('labelling/second-pass/labels.csv'))}
decided = {}
for line in open('labelling/adjudicate.txt'):
    if line.startswith('#') or not line.strip():
        continue
    k, cls, reason = line.rstrip('\n').split(',', 2)
    decided[to_set[int(k)]] = (cls, reason)
norm = lambda c: 'uncertain_direct' if c == 'indirect' else c
rows = list(csv.DictReader(open(L + 'labels.csv')))
out, audit, changed = [], [], 0
for r in rows:
    e = int(r['episode'])
    if e in second:
        s = second[e]
        first, second_cls = norm(r['class']), s['class']
        if first == second_cls:
            final, reason = first, 'passes agree'
        else:
            final, reason = decided[e]
        audit.append([e, r['class'], r['note'], second_cls, s['note'].replace(',', ';'), final, reason.replace(',', ';')])
        changed += final != first
        r = {'episode': r['episode'], 'class': final, 'note': f"{r['note']}; second pass: {second_cls}"}
    out.append(r)
assert set(decided) == {e for e in second if norm(next(x for x in rows if int(x['episode']) == e)['class']) != second[e]['class']}
with open(L + 'second-pass.csv', 'w', newline='') as f:
    w = csv.writer(f, lineterminator='\n')
    w.writerow(['episode', 'first_class', 'first_note', 'second_class', 'second_note', 'decided_class', 'decided_because'])
    w.writerows(sorted(audit))
with open(L + 'labels.csv', 'w') as f:
    f.write('episode,class,note\n')
    for r in out:
        f.write(f"{r['episode']},{r['class']},{r['note']}\n")
print(len(audit), 'second-pass rows;', changed, 'labels changed')
