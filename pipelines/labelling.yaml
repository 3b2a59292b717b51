# The agents whose evaluation episodes make up the labelled set in data/reference/labels/
# (docs/labelling.md): North Poster, batch 1600, 3M env steps; control, Faced Wall and Explore
# Bonus (seeds 0-2, shared with pipelines/strategies.yaml) plus Quadrant Position, Goal Distance and
# Left-Right (N) (seeds 0-1), each at its 8 analysed checkpoints from the 100 evaluation starts;
# and control agents (seeds 0-2) of the three maze variants where §K.1 reports corner testing:
# 2 Colors Sym., 1 Color and East Poster (batches 8-9, docs/labelling.md).
name: labelling
matrix:
  seed: {range: [0, 3]}
  aux: [none, faced_wall, explore_bonus, quadrant_position, goal_distance, left_right_n]
  variant: [2_symmetric_wall_colors, 1_wall_color, east_poster]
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
  variant_train:
    kind: train
    foreach: [seed, variant]
    params:
      seed: ${seed}
      aux: none
      variant: ${variant}
  variant_checkpoints:
    kind: checkpoint
    foreach: [seed, variant]
    inputs: [variant_train]
  variant_rollouts:
    kind: rollout-collect
    foreach: [seed, variant]
    inputs: [variant_checkpoints]
