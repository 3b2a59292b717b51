name: p
defaults:
  train: {total_step: 1e5}
stages:
  t: {kind: train}
