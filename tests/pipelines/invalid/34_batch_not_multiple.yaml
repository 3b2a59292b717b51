name: p
stages:
  t:
    kind: train
    params:
      batch_size: 150
