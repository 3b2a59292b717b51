name: p
matrix:
  aux: [none, faced_wal]
stages:
  t:
    kind: train
    foreach: [aux]
    params:
      aux: ${aux}
