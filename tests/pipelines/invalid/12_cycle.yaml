name: p
stages:
  a:
    kind: report
    inputs: [b]
  b:
    kind: report
    inputs: [a]
