name: p
stages:
  t:
    kind: train
    resources: {threads: 0}
