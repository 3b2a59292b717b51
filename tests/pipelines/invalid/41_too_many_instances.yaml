name: p
matrix:
  a: {range: [0, 1000000]}
  b: {range: [0, 1000000]}
stages:
  t:
    kind: train
    foreach: [a, b]
