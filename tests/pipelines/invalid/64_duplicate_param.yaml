name: p
stages:
  t:
    kind: train
    params:
      seed: 1
      seed: 2
