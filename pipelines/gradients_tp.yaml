# Terminal Prediction's gradient cosine (REFERENCE_SPEC §H.2, §K.6: the only negative one in the
# paper), computed both ways: against zero targets, as the original script did (no TP targets were
# attached during gradient collection), and against the true targets. Three agents (seeds 0-2),
# North Poster, batch 1600, 3M env steps, at the 8 analysed checkpoints (§E.1); the paper pools 10.
# scripts/cosine_summary.py summarises the six gradients entries per agent, pooled and across agents.
name: gradients_tp
matrix:
  seed: {range: [0, 3]}
  tp_targets: [zero, "true"]
defaults:
  train:
    variant: north_poster
    batch_size: 1600
    total_steps: 3e6
stages:
  train:
    kind: train
    foreach: [seed]
    params:
      seed: ${seed}
      aux: terminal_prediction
  checkpoints:
    kind: checkpoint
    foreach: [seed]
    inputs: [train]
  gradients:
    kind: gradient-cosine
    foreach: [seed, tp_targets]
    inputs: [checkpoints]
    params:
      tp_targets: ${tp_targets}
  report:
    kind: report
    inputs: [gradients]
    params:
      title: "Terminal Prediction gradient cosines, zero vs true targets (Fig. 11)"
      group_by: aux
