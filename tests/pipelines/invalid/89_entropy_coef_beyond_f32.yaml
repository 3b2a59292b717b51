name: p
stages:
  t:
    kind: train
    params: {entropy_coef: 1e300}
