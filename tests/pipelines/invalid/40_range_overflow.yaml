name: p
matrix:
  seed: {range: [-9223372036854775808, 9223372036854775807]}
stages:
  t: {kind: train}
