#!/usr/bin/env bash
# Sets up and runs the main job on the small default pipeline (every stage kind: 2 seeds × 2
# conditions trained, checkpointed, rolled out, classified, scored, compared and reported; a few
# minutes on 2 cores). A second run computes nothing.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh
cargo build --release --locked
"${CARGO_TARGET_DIR:-target}/release/mwm-pipe" run pipelines/quickstart.yaml -j 2
echo "report: reports/quickstart/index.html"
