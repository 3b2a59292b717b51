name: p
matrix:
  seed: [0, 1]
stages:
  t: {kind: train, foreach: [sede], params: {seed: 0}}
