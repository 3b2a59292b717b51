name: p
? {a: 1}
: 2
stages:
  t: {kind: train}
