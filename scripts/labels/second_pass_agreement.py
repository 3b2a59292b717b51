# Agreement of the blind second pass with the first labels (data/reference/labels/second-pass.csv).
# Run: $HOME/.cache/mwm-pipe/venv/bin/python scripts/labels/second_pass_agreement.py
import csv, collections
rows = list(csv.DictReader(open('data/reference/labels/second-pass.csv')))
norm = lambda c: 'uncertain_direct' if c == 'indirect' else c
spatial = lambda c: c in ('direct', 'uncertain_direct', 'corner_test')
cls = ['direct', 'uncertain_direct', 'corner_test', 'circling', 'stuck']
n = len(rows)
for other in ('second_class', 'decided_class'):
    same = sum(norm(r['first_class']) == r[other] for r in rows)
    sp = sum(spatial(norm(r['first_class'])) == spatial(r[other]) for r in rows)
    print(f'first vs {other}: 5-class {same}/{n} = {100*same/n:.1f} %, spatial {sp}/{n} = {100*sp/n:.1f} %')
    c = collections.Counter((norm(r['first_class']), r[other]) for r in rows)
    print(f'| first \\ {other} | ' + ' | '.join(cls) + ' |')
    for a in cls:
        print(f'| {a} | ' + ' | '.join(str(c[(a, b)]) for b in cls) + ' |')
same = sum(r['second_class'] == r['decided_class'] for r in rows)
print(f'second pass kept after deciding: {same}/{n}')
