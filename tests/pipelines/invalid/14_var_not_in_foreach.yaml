name: p
matrix:
  seed: [0, 1]
  aux: [none]
stages:
  t:
    kind: train
    foreach: [seed]
    params:
      aux: ${aux}
