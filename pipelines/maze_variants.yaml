# The seven maze variants (REFERENCE_SPEC §A.3, §E.3, §K.1; Figs. 4-5): control agents (no auxiliary
# task), batch 1600, 3M env steps, 10 trials each, their 8 analysed checkpoints run from the 100
# evaluation starts and classified into strategies. North Poster's agents are aux_tasks.yaml's
# controls (same params, same key: trained once).
# A reduced study: `--set matrix.seed='{range: [0, 3]}'`.
name: maze_variants
executor:
  kinds:
    train: {time: "02:00:00", memory: 2G}
    checkpoint: {pack: 20, time: "00:30:00", memory: 2G}
    rollout-collect: {pack: 10, time: "00:30:00", memory: 2G}
    classify: {pack: 20, time: "00:30:00", memory: 2G}
    report: {time: "00:30:00", memory: 4G}
matrix:
  seed: {range: [0, 10]}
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
    batch_size: 1600
    total_steps: 3e6
    aux: none
    aux_coef: 1.0
stages:
  variant_train:
    kind: train
    foreach: [seed, variant]
    params:
      seed: ${seed}
      variant: ${variant}
  variant_checkpoints:
    kind: checkpoint
    foreach: [seed, variant]
    inputs: [variant_train]
  variant_rollouts:
    kind: rollout-collect
    foreach: [seed, variant]
    inputs: [variant_checkpoints]
  strategy_model:
    kind: strategy-model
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
