name: p
stages:
  t:
    kind: train
    resources: {gpus: 1}
