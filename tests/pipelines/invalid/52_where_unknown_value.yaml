name: p
matrix:
  seed: [0, 1]
  aux: [none, faced_wall]
stages:
  t:
    kind: train
    foreach: [seed, aux]
    where: {aux: [none, faced_wal]}
