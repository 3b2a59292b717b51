name: p
stages:
  t:
    kind: train
    params:
      total_steps: -5
