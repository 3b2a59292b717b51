# The whole study at a small scale: 2 seeds × 2 conditions (control, Faced Wall) on 4 Wall Colors,
# 1M env steps each. Every stage kind runs: the analysed checkpoints (§E.1) are run from the 100
# evaluation starts and classified into strategies, the first actor layer is scored for spatial and
# direction representations, the Faced Wall agents' RL and auxiliary gradients are compared
# (gradient-cosine needs an auxiliary task, hence `where`), strategy use is set beside the biology
# vocabulary, and the report draws every figure whose data exists into reports/quickstart/index.html.
# `mwm-pipe run pipelines/quickstart.yaml -j 2` (a few minutes on 2 cores).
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
  gradients:
    kind: gradient-cosine
    foreach: [seed, aux]
    where: {aux: faced_wall}
    inputs: [checkpoints]
  biology:
    kind: compare-to-biology
    inputs: [strategies]
  report:
    kind: report
    inputs: [train, strategies, representation, gradients, biology]
    params:
      title: "Quickstart: 4 Wall Colors, control vs Faced Wall"
      group_by: aux
  # The paper's claims (§K) judged from the report's tables: reports/quickstart/findings/findings.md.
  findings:
    kind: findings
    inputs: [report]
