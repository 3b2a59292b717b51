name: p
stages:
  r:
    kind: report
    inputs: [r]
