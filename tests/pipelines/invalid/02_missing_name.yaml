stages:
  t: {kind: train}
