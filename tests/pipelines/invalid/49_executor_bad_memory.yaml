name: p
executor:
  type: slurm
  memory: 2GB
stages:
  t: {kind: train}
