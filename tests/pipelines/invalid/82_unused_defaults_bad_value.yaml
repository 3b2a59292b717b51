name: p
defaults:
  checkpoint: {steps: bad}
stages:
  t: {kind: train}
