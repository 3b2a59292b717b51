name: p
stagess:
  t: {kind: train}
