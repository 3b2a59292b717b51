name: p
executor: pbs
stages:
  t: {kind: train}
