#!/usr/bin/env bash
# Sets up and runs the main job on the small default pipeline (every stage kind: 2 seeds × 2
# conditions trained, checkpointed, rolled out, classified, scored, compared and reported; a few
# minutes on 2 cores). A second run computes nothing. The default build trains on the native
# backend and needs no libtorch (scripts/setup.sh is for the `tch` feature, which the tests use).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
cargo build --release --locked
"${CARGO_TARGET_DIR:-target}/release/mwm-pipe" run pipelines/quickstart.yaml -j 2
echo "report: reports/quickstart/index.html"
