name: p
matrix:
  seed: [0, 1]
stages:
  t:
    kind: train
    foreach: [seed]
    params:
      seed: ${sed}
