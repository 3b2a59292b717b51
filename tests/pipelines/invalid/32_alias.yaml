name: p
stages:
  t: &base {kind: train}
  u: *base
