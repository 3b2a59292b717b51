#!/usr/bin/env bash
# Sets up and runs the main job on the small default configuration. Until the pipeline engine lands,
# that is: conformance replay of the golden traces, the arena figure of every variant, and the env
# benchmark.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh
cargo build --release --locked
bin=target/release/mwm-pipe
[ -n "${CARGO_TARGET_DIR:-}" ] && bin="$CARGO_TARGET_DIR/release/mwm-pipe"
if [ -d ../shared/golden ]; then
  "$bin" env replay ../shared/golden/*.jsonl | tail -n 1
fi
mkdir -p reports/arena
for v in 4_wall_colors 2_asymmetric_wall_colors 2_symmetric_wall_colors 1_wall_color north_poster east_poster west_poster; do
  "$bin" env render --variant "$v" --out "reports/arena/$v.png" --x 100 --y 200 --theta -0.6
done
"$bin" bench env
