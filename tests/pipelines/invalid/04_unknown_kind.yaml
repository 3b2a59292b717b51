name: p
stages:
  t:
    kind: trian
