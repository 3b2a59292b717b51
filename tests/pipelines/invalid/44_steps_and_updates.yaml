name: p
stages:
  t: {kind: train}
  c:
    kind: checkpoint
    inputs: [t]
    params:
      steps: [0]
      updates: [0]
