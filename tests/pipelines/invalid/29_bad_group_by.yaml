name: p
stages:
  t: {kind: train}
  r:
    kind: report
    inputs: [t]
    params: {group_by: colour}
