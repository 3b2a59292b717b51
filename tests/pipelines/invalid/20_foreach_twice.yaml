name: p
matrix:
  seed: [0]
stages:
  t:
    kind: train
    foreach: [seed, seed]
