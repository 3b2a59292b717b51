name: p
stages:
  t:
    kind: train
    resources: {threads: 1, time: 4h}
