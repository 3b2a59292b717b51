name: p
matrix: {}
stages:
  t: {kind: train, foreach: [seed]}
