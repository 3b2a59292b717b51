name: p
stages:
  t: {kind: train}
  r:
    kind: report
    inputs: [trian]
