name: p
matrix:
  seed: [0, 1, 0]
stages:
  t: {kind: train}
