# The batch-size study (REFERENCE_SPEC §E.2-§E.3, §K.2; Fig. 6): control agents on North Poster,
# batches 800 … 12800 (100 envs × 8 … 128 steps), 3M env steps, trials t0-t4 (seeds 0-4) for every
# batch as the paper's configs create them. Batches 1600 and 3200 are aux_tasks.yaml's controls
# (same params, same key: trained once).
# A reduced study: `--set matrix.seed='{range: [0, 3]}'`.
name: batch_size
executor:
  kinds:
    train: {time: "02:00:00", memory: 2G}
    report: {time: "00:30:00", memory: 4G}
matrix:
  seed: {range: [0, 5]}
  batch: [800, 1600, 3200, 6400, 12800]
defaults:
  train:
    variant: north_poster
    total_steps: 3e6
    aux: none
    aux_coef: 1.0
stages:
  batch_train:
    kind: train
    foreach: [seed, batch]
    params:
      seed: ${seed}
      batch_size: ${batch}
  batch_report:
    kind: report
    inputs: [batch_train]
    params:
      title: "Batch size, control, North Poster (Fig. 6)"
      group_by: batch_size
