# The report of a tiny study for the headless-browser check (scripts/test-browser.sh): 2 seeds ×
# control / Faced Wall on 4 Wall Colors, 32,000 env steps, every analysis kind the report draws, and a
# second report (learning curves by seed) and the findings, so the page checked is the combined page
# of two reports and the findings table, whose rows link into the first report.
name: browser
matrix:
  seed: {range: [0, 2]}
  aux: [none, faced_wall]
defaults:
  train: {variant: 4_wall_colors, batch_size: 1600, total_steps: 32000}
stages:
  train:
    kind: train
    foreach: [seed, aux]
    params: {seed: '${seed}', aux: '${aux}'}
  checkpoints:
    kind: checkpoint
    foreach: [seed, aux]
    inputs: [train]
    params: {updates: [0, 10, 19]}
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
  curves:
    kind: report
    inputs: [train]
    params: {title: "Learning curves by seed", group_by: seed}
  findings:
    kind: findings
    inputs: [report]
