# Spatial vs non-spatial strategy use early and late in learning (REFERENCE_SPEC §J, §K.9; paper
# Fig. 16): Faced Wall agents on North Poster, batch 1600, 3M env steps (3 seeds here; the paper
# pools 10), early = the checkpoint nearest 80,000 steps, late = nearest 1,600,000, next to the
# animal reference table (which ships no values: see data/reference/biology/README.md).
name: biology
matrix:
  seed: {range: [0, 3]}
  aux: [faced_wall]
defaults:
  train:
    variant: north_poster
    batch_size: 1600
    total_steps: 3e6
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
  biology:
    kind: compare-to-biology
    inputs: [strategies]
  report:
    kind: report
    inputs: [strategies, biology]
    params:
      title: "Spatial strategy use early and late, Faced Wall agents (Fig. 16)"
      group_by: aux
