# The paper's auxiliary-task study (REFERENCE_SPEC §E.3) at full scale: control, the 13 tasks and
# FW+QP on North Poster, width 16, 100 envs, 3M env steps, 10 trials (seeds 0-9), batch 1600 and
# 3200 — 300 agents — with every analysis the paper ran on them: the 8 analysed checkpoints of each
# (§E.1), 100 evaluation episodes per checkpoint classified into strategies (§F.2, §G; Figs. 9-10),
# representation scores (§I; batch 1600, Figs. 13-15), gradient cosines of every single task
# (§H; batch 1600, Figs. 11-12), the biology comparison of the Faced Wall agents (§J, Fig. 16), and one
# report per batch size (Figs. 7, 8, 9, 11-16).
#
# A reduced study: `mwm-pipe run pipelines/aux_tasks.yaml --set matrix.seed='{range: [0, 3]}' -j 2`.
# Every stage here is also a stage of pipelines/paper.yaml with the same name, so the two share
# every store entry (tests/pipeline.rs checks it).
name: aux_tasks
# `run --executor slurm` requests (docs/slurm.md); `run` alone computes locally.
executor:
  kinds:
    train: {time: "02:00:00", memory: 2G}
    checkpoint: {pack: 20, time: "00:30:00", memory: 2G}
    rollout-collect: {pack: 10, time: "00:30:00", memory: 2G}
    classify: {pack: 20, time: "00:30:00", memory: 2G}
    representation-score: {pack: 10, time: "00:30:00", memory: 2G}
    gradient-cosine: {time: "01:00:00", memory: 2G}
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
  rollouts:
    kind: rollout-collect
    foreach: [seed, batch, aux]
    inputs: [checkpoints]
  strategy_model:
    kind: strategy-model
  strategies:
    kind: classify
    foreach: [seed, batch, aux]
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
    inputs: [train, strategies, representation, gradients, biology]
    params:
      title: "Auxiliary tasks, North Poster, batch ${batch} (Figs. 7-9, 11-16)"
      group_by: aux
