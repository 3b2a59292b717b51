name: p
defaults:
  train:
    seed: 1
    total_steps: lots
stages:
  t: {kind: train}
