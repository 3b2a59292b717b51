name: p
matrix:
  seed: {range: [0]}
stages:
  t: {kind: train}
