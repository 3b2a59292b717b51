# A small end-to-end run: 2 seeds × 2 conditions on 4 Wall Colors, 1M env steps each, their 8
# analysed checkpoints run from the 100 evaluation starts and classified into strategies, and their
# first actor layer scored for spatial and direction representations
# (≈1 minute on 2 cores with -j 2). `mwm-pipe run pipelines/quickstart.yaml -j 2`
name: quickstart
matrix:
  seed: {range: [0, 2]}
  aux: [none, faced_wall]
defaults:
  train:
    variant: 4_wall_colors
    batch_size: 1600
    total_steps: 1e6
stages:
  train:
    kind: train
    foreach: [seed, aux]
    params:
      seed: ${seed}
      aux: ${aux}
  checkpoints:
    kind: checkpoint
    foreach: [seed, aux]
    inputs: [train]
  rollouts:
    kind: rollout-collect
    foreach: [seed, aux]
    inputs: [checkpoints]
  strategy_model:
    kind: strategy-model
  strategies:
    kind: classify
    foreach: [seed, aux]
    inputs: [rollouts, strategy_model]
  representation:
    kind: representation-score
    foreach: [seed, aux]
    inputs: [checkpoints, strategies]
  curves:
    kind: report
    inputs: [train, strategies, representation]
    params:
      title: "Quickstart: 4 Wall Colors, control vs Faced Wall"
      group_by: aux
