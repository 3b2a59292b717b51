#!/usr/bin/env bash
# Trainer fidelity check (issue: agent and trainer): the paper's configuration, 3 seeds per condition,
# 3M env steps each, two runs at a time; then learning curves and the mean episode length over each
# run's last 100k steps. ~5 minutes on 2 cores. Usage: scripts/validate-trainer.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
out=${1:-data/validation}
bin=${CARGO_TARGET_DIR:-target}/release/mwm-pipe
cargo build --release --locked
mkdir -p "$out"
conditions=(
  "4wall_b1600_control variant=4_wall_colors batch_size=1600 aux=none"
  "np_b3200_control variant=north_poster batch_size=3200 aux=none"
  "np_b1600_control variant=north_poster batch_size=1600 aux=none"
  "np_b1600_fw variant=north_poster batch_size=1600 aux=faced_wall"
)
for seed in 0 1 2; do
  for c in "${conditions[@]}"; do echo "$seed $c"; done
done | xargs -P 2 -L 1 bash -c '"$0" train --quiet --set seed=$1 --set $3 --set $4 --set $5 --out "'"$out"'/$2_s$1"' "$bin"
runs() { echo "$out/$1_s0,$out/$1_s1,$out/$1_s2"; }
"$bin" report curves --title "4 Wall Colors, batch 1600" --out docs/validation/4_wall_colors_b1600.png \
  --series "control=$(runs 4wall_b1600_control)"
"$bin" report curves --title "North Poster, batch 3200" --out docs/validation/north_poster_b3200.png \
  --series "control=$(runs np_b3200_control)"
"$bin" report curves --title "North Poster, batch 1600" --out docs/validation/north_poster_b1600.png \
  --series "control=$(runs np_b1600_control)" --series "Faced Wall=$(runs np_b1600_fw)"
