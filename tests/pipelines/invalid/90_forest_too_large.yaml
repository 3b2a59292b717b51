name: p
stages:
  m:
    kind: strategy-model
    params: {trees: 100000000}
