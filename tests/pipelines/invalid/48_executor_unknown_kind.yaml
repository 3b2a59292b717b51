name: p
executor:
  type: slurm
  kinds:
    trian: {memory: 2G}
stages:
  t: {kind: train}
