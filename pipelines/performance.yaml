# Auxiliary losses and performance (REFERENCE_SPEC §K.3, §K.4, §K.8; paper Figs. 7, 8, 15) from the
# North Poster, batch 1600, 3M-step agents other pipelines already trained: control, Faced Wall,
# Quadrant Position (representation.yaml), Explore Bonus (strategies.yaml), Goal Distance
# (gradients.yaml) and Left/Right (N), seeds 0-2, and Terminal Prediction seed 0
# (gradients_tp.yaml). Over such a store only the report runs. Fig. 15 needs FW+QP agents
# (aux faced_wall+quadrant_position, with their representation scores); without them it is skipped.
name: performance
matrix:
  seed: {range: [0, 3]}
  aux:
    - none
    - goal_distance
    - left_right_n
    - faced_wall
    - quadrant_position
    - explore_bonus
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
  train_tp:
    kind: train
    params:
      seed: 0
      aux: terminal_prediction
  report:
    kind: report
    inputs: [train, train_tp]
    params:
      title: "Auxiliary tasks, North Poster, batch 1600 (Figs. 7, 8, 15)"
      group_by: aux
