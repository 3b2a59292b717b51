name: p
matrix:
  seed: {}
stages:
  t: {kind: train}
