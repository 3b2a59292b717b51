# The measurement behind docs/representation.md's choice of spatial kernel and of combining the
# start sets: representation scores (REFERENCE_SPEC §I) of every batch-1600 condition of §E.3
# (control, the 13 tasks and FW+QP) on North Poster, 3M env steps, seeds 0-2, at the 8 analysed
# checkpoints (§E.1). The same train and checkpoint instances as pipelines/aux_tasks.yaml reduced to
# seeds 0-2; no classify input (the scores do not depend on it). Run it once per choice:
#   mwm-pipe run pipelines/representation_kernels.yaml \
#     --set representation.spatial_kernel=gaussian_truncated --set representation.combine=pooled
name: representation_kernels
matrix:
  seed: {range: [0, 3]}
  aux:
    - none
    - goal_distance
    - angle_distance_e
    - angle_distance_n
    - angle_distance_e+angle_distance_n
    - terminal_prediction
    - left_right_e
    - left_right_n
    - left_right_e+left_right_n
    - faced_wall
    - quadrant_position
    - faced_wall+quadrant_position
    - distance_reward
    - explore_bonus
defaults:
  train:
    variant: north_poster
    batch_size: 1600
    total_steps: 3e6
    aux_coef: 1.0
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
  representation:
    kind: representation-score
    foreach: [seed, aux]
    inputs: [checkpoints]
