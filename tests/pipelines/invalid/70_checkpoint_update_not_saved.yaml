name: p
stages:
  t:
    kind: train
    params: {batch_size: 1600, total_steps: 32000}
  c:
    kind: checkpoint
    inputs: [t]
    params:
      updates: [0, 7]
