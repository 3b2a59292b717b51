# Gradient cosine similarity between RL and auxiliary gradients (REFERENCE_SPEC §H.2, §K.6; paper
# Figs. 11-12) for one agent per task kind: Goal Distance (numerical), Faced Wall (categorical) and
# Explore Bonus (reward), North Poster, batch 1600, 3M env steps, seed 0, at the 8 analysed
# checkpoints (§E.1). The agents are those of pipelines/labelling.yaml. The paper pools 10 agents.
name: gradients
matrix:
  seed: [0]
  aux: [goal_distance, faced_wall, explore_bonus]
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
  gradients:
    kind: gradient-cosine
    foreach: [seed, aux]
    inputs: [checkpoints]
  report:
    kind: report
    inputs: [gradients]
    params:
      title: "Gradient cosine similarities, North Poster, batch 1600 (Figs. 11-12)"
      group_by: aux
