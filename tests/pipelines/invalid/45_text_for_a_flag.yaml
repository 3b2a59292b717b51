name: p
stages:
  t:
    kind: train
    params:
      use_gae: maybe
