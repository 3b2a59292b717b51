name: p
matrix:
  key: [1, 2]
stages:
  t: {kind: train}
