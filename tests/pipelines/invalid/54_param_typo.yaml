name: p
stages:
  t:
    kind: train
    params:
      total_step: 1e5
