# The width-64 reference agents of Fig. 10 (REFERENCE_SPEC §E.3, §K.5): control on North Poster,
# width 64, batch 19,200 (96 envs × 200 steps), 16 minibatches, 1e7 env steps, 10 trials. §E.1 names
# no checkpoints for them; the 8 analysed here sit at the same fractions of the run as the batch-1600
# checkpoints of a 3M-step run (≈0, 1e5, 2e5, 3e5, 5e5, 1e6, 1.5e6, 2.5e6 of 3e6 → × 10/3), each the
# saved update nearest in env steps (a checkpoint every 10 updates = 192,000 steps).
# A reduced study: `--set matrix.seed='{range: [0, 3]}'`.
name: width64
executor:
  kinds:
    train: {time: "04:00:00", memory: 2G}
    report: {time: "00:30:00", memory: 4G}
matrix:
  seed: {range: [0, 10]}
defaults:
  train:
    variant: north_poster
    aux: none
    aux_coef: 1.0
    width: 64
    envs: 96
    batch_size: 19200
    minibatches: 16
    total_steps: 1e7
stages:
  width64_train:
    kind: train
    foreach: [seed]
    params:
      seed: ${seed}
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
  strategy_model:
    kind: strategy-model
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
