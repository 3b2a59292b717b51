name: p
stages: {}
