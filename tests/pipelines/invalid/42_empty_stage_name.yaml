name: p
stages:
  "": {kind: train}
