name: p
stages:
  t: {kind: train}
  r:
    kind: report
    inputs: [t]
    params: {figures: {fig08: {width: 1000000}}}
