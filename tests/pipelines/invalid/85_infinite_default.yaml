name: p
defaults:
  train: {gamma: .inf}
stages:
  t: {kind: train}
