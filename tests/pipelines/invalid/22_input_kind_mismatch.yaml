name: p
stages:
  t: {kind: train}
  r: {kind: report, inputs: [t]}
  c:
    kind: checkpoint
    inputs: [r]
