name: p
stages:
  t:
    kind: train
    param: {seed: 1}
