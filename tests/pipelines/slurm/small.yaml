# The quickstart's shape at a fraction of its cost, for scripts/test-slurm.sh: 2 seeds × 2
# conditions through every stage kind (fan-out, fan-in, a report), small enough for CI's 2 cores.
# Its executor section exercises the Slurm settings: at most 3 tasks in the queue (so the 4 train
# instances go in two waves) and rollouts packed two per task.
name: slurm_small
matrix:
  seed: {range: [0, 2]}
  aux: [none, faced_wall]
executor:
  type: local
  array_limit: 2
  max_jobs: 3
  poll: 0.5
  time: "10:00"
  kinds:
    rollout-collect: {pack: 2}
defaults:
  train: {envs: 20, minibatches: 4, total_steps: 16000, checkpoint_interval: 10, variant: 4_wall_colors}
stages:
  train:
    kind: train
    foreach: [seed, aux]
    params: {seed: "${seed}", aux: "${aux}"}
  checkpoints:
    kind: checkpoint
    foreach: [seed, aux]
    inputs: [train]
    params: {updates: [0, 10, 49]}
  rollouts:
    kind: rollout-collect
    foreach: [seed, aux]
    inputs: [checkpoints]
    params: {starts: representation_rim}
  model:
    kind: strategy-model
    params: {labels: tests/fixtures/labels-small, trees: 10}
    resources: {cpus: 1, time: "5:00"}
  strategies:
    kind: classify
    foreach: [seed, aux]
    inputs: [rollouts, model]
  curves:
    kind: report
    inputs: [train, strategies]
    params: {group_by: aux}
