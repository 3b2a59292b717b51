name: p
stages:
  t:
    params: {seed: 1}
