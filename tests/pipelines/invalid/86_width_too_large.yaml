name: p
stages:
  t:
    kind: train
    params: {width: 50000}
