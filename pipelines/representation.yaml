# Spatial and direction representations of the first actor layer (REFERENCE_SPEC §I, §K.7; paper
# Figs. 13-14): control, Faced Wall and Quadrant Position agents on North Poster, batch 1600, 3M env
# steps, 3 seeds each (the agents of pipelines/labelling.yaml, so a store that has run it trains
# nothing). At each agent's 8 analysed checkpoints (§E.1) the deterministic policy runs from the 116
# rim and 100 random starts; the direct-strategy share comes from classifying the 100 evaluation
# episodes of the same checkpoints.
name: representation
matrix:
  seed: {range: [0, 3]}
  aux: [none, faced_wall, quadrant_position]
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
  representation:
    kind: representation-score
    foreach: [seed, aux]
    inputs: [checkpoints, strategies]
  report:
    kind: report
    inputs: [train, strategies, representation]
    params:
      title: "Representations, North Poster, batch 1600 (Figs. 13-14)"
      group_by: aux
