name: p
stages:
  t:
    kind: train
    params:
      variant: south_poster
