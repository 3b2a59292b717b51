name: p
stages:
  t:
    kind: train
    params: {envs: 10000, num_steps: 1000}
