name: p
stages:
  t:
    kind: train
    params: {width: 1000000000}
