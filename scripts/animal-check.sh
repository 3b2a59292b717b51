#!/usr/bin/env bash
# The animal-track classifiers against the hand labels of Gehring et al. 2015 (sets 1 and 2: 444
# rat tracks of 37 rats), which stay outside the repository (their licence is not ours):
#
#   bash scripts/animal-check.sh DIR [--json] [--errors]
#
# DIR holds gehring2015_dev_tracks.parquet and gehring2015_dev_labels.csv (README there). Prints,
# leave-one-rat-out, the forest's and the Gehring rules' confusion matrices, agreement and Cohen's
# κ at the strategy and spatial levels, and the Garthe rules' (docs/animal_tracks.md).
set -euo pipefail
dir=${1:?usage: bash scripts/animal-check.sh DIR [--json] [--errors]}
shift
for f in gehring2015_dev_tracks.parquet gehring2015_dev_labels.csv; do
  [[ -f "$dir/$f" ]] || { echo "scripts/animal-check.sh: $dir/$f is missing" >&2; exit 2; }
done
bin=${MWM_PIPE:-target/release/mwm-pipe}
[[ -x "$bin" ]] || { echo "scripts/animal-check.sh: $bin is missing: cargo build --release" >&2; exit 2; }
# Pool radius 100 cm at the origin, platform at (-50, 10); the original software counts the rat on
# the 6 cm platform within 9 cm of its centre.
exec "$bin" tool strategy-eval --arena circle \
  --trajectories "$dir/gehring2015_dev_tracks.parquet" \
  --labels "$dir/gehring2015_dev_labels.csv" --vocabulary gehring \
  --center 0,0 --radius 100 --platform -50,10,9 "$@"
