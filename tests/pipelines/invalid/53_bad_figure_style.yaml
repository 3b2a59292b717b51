name: p
matrix:
  seed: [0]
stages:
  t:
    kind: train
    foreach: [seed]
  r:
    kind: report
    inputs: [t]
    params:
      figures: {fig04: {width: wide}}
