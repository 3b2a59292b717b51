#!/usr/bin/env bash
# Sets up (libtorch, a Python venv with polars/pandas/pyarrow/tensorboard) and runs the whole test suite:
# formatting, lints of both feature sets (the default build and `--features tch`), the unit and
# integration tests with `--features tch` (so the libtorch gradient oracle runs) plus the
# default build's own tests (tests/without_tch.rs: tch refused with the rebuild hint) and fault
# tests (tests/faults.rs, whose run as another user needs a binary that links no libtorch), the Python
# checks that outputs load directly in polars and pandas, that TensorBoard reads the event files,
# and of scripts/tp_loss_bounds.py, the report page in headless Chromium
# (scripts/test-browser.sh), and the Slurm executor against a private single-node Slurm
# (scripts/test-slurm.sh; needs root; MWM_PIPE_SKIP_SLURM=1 skips it, saying so). This is the
# README's test command and what CI (.ci/run) calls.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh
venv=${MWM_PIPE_VENV:-.venv}
if ! "$venv/bin/python" -c "import polars, pandas, pyarrow, tensorboard" 2>/dev/null; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check polars pandas pyarrow tensorboard
fi
cargo fmt --all -- --check
cargo clippy --release --all-targets --locked -- -D warnings
cargo clippy --release --all-targets --locked --features tch -- -D warnings
cargo test --release --locked --test without_tch --test faults
cargo test --release --locked --features tch
"$venv/bin/python" tests/python/read_outputs.py "${CARGO_TARGET_DIR:-target}/release/mwm-pipe"
"$venv/bin/python" tests/python/read_tensorboard.py "${CARGO_TARGET_DIR:-target}/release/mwm-pipe"
"$venv/bin/python" tests/python/tp_loss_bounds_check.py
bash scripts/test-browser.sh
if [ "${MWM_PIPE_SKIP_SLURM:-}" = 1 ]; then
  echo "test.sh: SKIPPED the Slurm executor test (MWM_PIPE_SKIP_SLURM=1)" >&2
else
  bash scripts/test-slurm.sh
fi
