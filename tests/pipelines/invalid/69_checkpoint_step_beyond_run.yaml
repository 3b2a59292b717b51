name: p
defaults:
  train: {batch_size: 1600, total_steps: 32000}
stages:
  t: {kind: train}
  c:
    kind: checkpoint
    inputs: [t]
    params: {steps: [0, 16000, 1e6]}
