name: p
# café au lait
stages:
  t: {kind: train}
