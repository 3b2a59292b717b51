# The paper's auxiliary-task study (REFERENCE_SPEC §E.3) at full scale: North Poster, width 16,
# 100 envs, 3M env steps, 10 trials per condition, batch 1600 and 3200 — 280 agents.
# Later stages (rollout-collect, classify, gradient-cosine, representation-score,
# compare-to-biology) are added here as their kinds land.
name: aux_tasks
# `run --executor slurm` requests (docs/slurm.md); `run` alone computes locally.
executor:
  kinds:
    train: {time: "02:00:00", memory: 2G}
    checkpoint: {pack: 20, time: "00:30:00", memory: 2G}
    report: {time: "00:30:00", memory: 4G}
matrix:
  seed: {range: [0, 10]}
  batch: [1600, 3200]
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
    total_steps: 3e6
    aux_coef: 1.0
stages:
  train:
    kind: train
    foreach: [seed, batch, aux]
    params:
      seed: ${seed}
      batch_size: ${batch}
      aux: ${aux}
  checkpoints:
    kind: checkpoint
    foreach: [seed, batch, aux]
    inputs: [train]
  learning_curves:
    kind: report
    foreach: [batch]
    inputs: [train]
    params:
      title: "Auxiliary tasks, North Poster (Fig. 8)"
      group_by: aux
