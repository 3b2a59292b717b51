name: "my pipe"
stages:
  t: {kind: train}
