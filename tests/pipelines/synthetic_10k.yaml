# 10,000 instances (5,000 train + 5,000 checkpoint) for timing `mwm-pipe plan`.
name: synthetic_10k
matrix:
  seed: {range: [0, 1000]}
  aux: [none, faced_wall, quadrant_position, goal_distance, explore_bonus]
stages:
  train:
    kind: train
    foreach: [seed, aux]
    params: {seed: "${seed}", aux: "${aux}", total_steps: 1e5}
  checkpoints:
    kind: checkpoint
    foreach: [seed, aux]
    inputs: [train]
