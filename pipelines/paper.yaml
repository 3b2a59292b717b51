# The whole paper (REFERENCE_SPEC §E-§K) in one file: the auxiliary-task study (aux_tasks.yaml), the
# maze variants (maze_variants.yaml), the batch-size study (batch_size.yaml) and the width-64 agents
# (width64.yaml), with the same stage names and params as those files so that all five share every
# store entry (an agent two studies use, e.g. the North Poster batch-1600 control, is trained once;
# tests/pipeline.rs checks that every instance of each study file is an instance of this one with the
# same key). One file rather than an include mechanism: a study is a plain pipeline that runs on
# its own, and this file is their union (docs/pipeline.md).
#
# Full: `mwm-pipe run pipelines/paper.yaml -j 2`. Reduced (3 seeds of everything):
# `mwm-pipe run pipelines/paper.yaml --set matrix.seed='{range: [0, 3]}' -j 2`.
name: paper
executor:
  kinds:
    train: {time: "04:00:00", memory: 2G}
    checkpoint: {pack: 20, time: "00:30:00", memory: 2G}
    rollout-collect: {pack: 10, time: "00:30:00", memory: 2G}
    classify: {pack: 20, time: "00:30:00", memory: 2G}
    representation-score: {pack: 10, time: "00:30:00", memory: 2G}
    gradient-cosine: {time: "01:00:00", memory: 2G}
    report: {time: "00:30:00", memory: 4G}
matrix:
  seed: {range: [0, 10]}
  batch: [800, 1600, 3200, 6400, 12800]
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
  variant:
    - 4_wall_colors
    - 2_asymmetric_wall_colors
    - 2_symmetric_wall_colors
    - 1_wall_color
    - north_poster
    - east_poster
    - west_poster
defaults:
  train:
    variant: north_poster
    total_steps: 3e6
    aux_coef: 1.0
stages:
  train:
    kind: train
    foreach: [seed, batch, aux]
    where: {batch: [1600, 3200]}
    params:
      seed: ${seed}
      batch_size: ${batch}
      aux: ${aux}
  checkpoints:
    kind: checkpoint
    foreach: [seed, batch, aux]
    where: {batch: [1600, 3200]}
    inputs: [train]
  rollouts:
    kind: rollout-collect
    foreach: [seed, batch, aux]
    where: {batch: [1600, 3200]}
    inputs: [checkpoints]
  strategy_model:
    kind: strategy-model
  strategies:
    kind: classify
    foreach: [seed, batch, aux]
    where: {batch: [1600, 3200]}
    inputs: [rollouts, strategy_model]
  representation:
    kind: representation-score
    foreach: [seed, batch, aux]
    where: {batch: 1600}
    inputs: [checkpoints, strategies]
  # §K.6 measures every single-task condition (FW+QP and the control have no cosine to measure).
  gradients:
    kind: gradient-cosine
    foreach: [seed, batch, aux]
    where:
      batch: 1600
      aux:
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
        - distance_reward
        - explore_bonus
    inputs: [checkpoints]
  # §J compares the Faced Wall agents (batch 1600) with mice and humans.
  biology:
    kind: compare-to-biology
    foreach: [batch, aux]
    where: {batch: 1600, aux: faced_wall}
    inputs: [strategies]
  report:
    kind: report
    foreach: [batch]
    where: {batch: [1600, 3200]}
    inputs: [train, strategies, representation, gradients, biology]
    params:
      title: "Auxiliary tasks, North Poster, batch ${batch} (Figs. 7-9, 11-16)"
      group_by: aux
  variant_train:
    kind: train
    foreach: [seed, variant]
    params:
      seed: ${seed}
      variant: ${variant}
      batch_size: 1600
      aux: none
  variant_checkpoints:
    kind: checkpoint
    foreach: [seed, variant]
    inputs: [variant_train]
  variant_rollouts:
    kind: rollout-collect
    foreach: [seed, variant]
    inputs: [variant_checkpoints]
  variant_strategies:
    kind: classify
    foreach: [seed, variant]
    inputs: [variant_rollouts, strategy_model]
  variant_report:
    kind: report
    inputs: [variant_train, variant_strategies]
    params:
      title: "Maze variants, batch 1600 (Figs. 4-5)"
      group_by: variant
  batch_train:
    kind: train
    foreach: [seed, batch]
    where: {seed: [0, 1, 2, 3, 4]}
    params:
      seed: ${seed}
      batch_size: ${batch}
      aux: none
  batch_report:
    kind: report
    inputs: [batch_train]
    params:
      title: "Batch size, control, North Poster (Fig. 6)"
      group_by: batch_size
  width64_train:
    kind: train
    foreach: [seed]
    params:
      seed: ${seed}
      aux: none
      width: 64
      envs: 96
      batch_size: 19200
      minibatches: 16
      total_steps: 1e7
  width64_checkpoints:
    kind: checkpoint
    foreach: [seed]
    inputs: [width64_train]
    params:
      steps: [0, 3.3e5, 6.7e5, 1e6, 1.7e6, 3.3e6, 5e6, 8.3e6]
  width64_rollouts:
    kind: rollout-collect
    foreach: [seed]
    inputs: [width64_checkpoints]
  width64_strategies:
    kind: classify
    foreach: [seed]
    inputs: [width64_rollouts, strategy_model]
  width64_report:
    kind: report
    inputs: [width64_train, width64_strategies]
    params:
      title: "Width-64 agents, batch 19,200, 1e7 steps (Fig. 10)"
      group_by: width
  # One row per claim of §K.1-§K.9 from the five reports' tables: reports/paper/findings/findings.md
  # (docs/findings.md is a copy of the reduced study's).
  findings:
    kind: findings
    inputs: [report, variant_report, batch_report, width64_report]
