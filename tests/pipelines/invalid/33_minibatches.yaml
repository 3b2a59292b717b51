name: p
stages:
  t:
    kind: train
    params:
      minibatches: 7
