name: p
stages:
  t:
    kind: train
    params:
      lr: .nan
