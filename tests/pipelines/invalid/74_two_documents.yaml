name: p
stages:
  t: {kind: train}
---
name: q
