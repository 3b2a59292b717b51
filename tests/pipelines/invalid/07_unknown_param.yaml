name: p
stages:
  t:
    kind: train
    params:
      seed: 1
      learning_rate: 0.001
