# Applies a blind relabel under a revised GUIDE.md rule to the shipped set. The relabelled sample
# (tool label-sheets output, its labels.csv filled in by looking) maps back to the set through
# source_episode. Every relabelled episode gets a row in data/reference/labels/RECORD (old and new
# class and note); a changed label takes the new class, and its note gets "; TAG: new class" and,
# when the relabel marked it ambiguous, the relabel's "ambiguous: X or Y".
# Usage: python apply_relabel.py labelling/SAMPLE RECORD.csv "TAG"
# One-shot (it appends to the notes): run once per relabel.
import csv, sys
import polars as pl
sample_dir, record, tag = sys.argv[1:4]
L = 'data/reference/labels/'
sample = pl.read_parquet(f'{sample_dir}/episodes.parquet').filter(pl.col('t') == 0)
to_set = dict(zip(sample['episode'].to_list(), sample['source_episode'].to_list()))
new = {to_set[int(r['episode'])]: (int(r['episode']), r) for r in csv.DictReader(open(f'{sample_dir}/labels.csv'))}
assert len(new) == len(to_set), f'{len(to_set) - len(new)} sample episodes without a label'
norm = lambda c: 'uncertain_direct' if c == 'indirect' else c
rows = list(csv.DictReader(open(L + 'labels.csv')))
out, audit, changed = [], [], 0
for r in rows:
    e = int(r['episode'])
    if e in new:
        k, s = new[e]
        old_cls, new_cls = norm(r['class']), norm(s['class'])
        audit.append([e, k, old_cls, r['note'], new_cls, s['note'].replace(',', ';')])
        if old_cls != new_cls:
            changed += 1
            mark = s['note'][s['note'].find('ambiguous:'):] if 'ambiguous:' in s['note'] else ''
            note = f"{r['note']}; {tag}: {new_cls}" + (f" ({mark})" if mark else '')
            r = {'episode': r['episode'], 'class': new_cls, 'note': note.lstrip('; ')}
    out.append(r)
assert len(audit) == len(new), 'a relabelled episode is not in the shipped set'
with open(L + record, 'w', newline='') as f:
    w = csv.writer(f, lineterminator='\n')
    w.writerow(['episode', 'sheet_episode', 'old_class', 'old_note', 'new_class', 'new_note'])
    w.writerows(sorted(audit))
with open(L + 'labels.csv', 'w') as f:
    f.write('episode,class,note\n')
    for r in out:
        f.write(f"{r['episode']},{r['class']},{r['note']}\n")
print(len(audit), 'relabelled;', changed, 'labels changed')
