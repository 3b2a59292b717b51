name: p
matrix:
  aux: []
stages:
  t: {kind: train}
