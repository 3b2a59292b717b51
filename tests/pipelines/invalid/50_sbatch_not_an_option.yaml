name: p
executor:
  sbatch: [qos=short]
stages:
  t: {kind: train}
