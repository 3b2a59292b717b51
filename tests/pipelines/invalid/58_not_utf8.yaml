name: p
stages:
  t: {kind: trÿain}
