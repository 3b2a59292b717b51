name: p
matrix:
  seed: [0]
stages:
  t:
    kind: train
    foreach: [seeds]
