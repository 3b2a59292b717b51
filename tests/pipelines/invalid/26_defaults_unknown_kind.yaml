name: p
defaults:
  trainer: {seed: 1}
stages:
  t: {kind: train}
