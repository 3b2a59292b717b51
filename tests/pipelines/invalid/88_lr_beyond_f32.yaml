name: p
stages:
  t:
    kind: train
    params: {lr: 1e300}
