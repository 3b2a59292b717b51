name: p
stages:
  t: {kind: train}
  t: {kind: report}
