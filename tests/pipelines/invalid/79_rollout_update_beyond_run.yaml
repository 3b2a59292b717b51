name: p
stages:
  t:
    kind: train
    params: {batch_size: 1600, total_steps: 32000}
  r:
    kind: rollout-collect
    inputs: [t]
    params: {updates: [19, 20]}
