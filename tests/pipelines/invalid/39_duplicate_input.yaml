name: p
stages:
  t: {kind: train}
  c:
    kind: checkpoint
    inputs: [t, t]
