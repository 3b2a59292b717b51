name: p
matrix:
  aux: [none, faced_wall]
stages:
  t:
    kind: train
    foreach: [aux]
    where: {aux: []}
    params: {aux: '${aux}'}
