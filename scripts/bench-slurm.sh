#!/usr/bin/env bash
# Submits N trivial instances (the benchmark kind `bench-noop`, enabled by MWM_PIPE_BENCH_KINDS=1)
# with `run --executor slurm` and measures: seconds from start until all are submitted, the whole
# run, and the queue sampled every 0.2 s (tasks as `squeue -r` lists them, job records as `squeue`
# lists them, running tasks). Prints "queue bound held" iff the queue never held more than MAX_JOBS
# of the run's tasks.
#
#   N=1000 MAX_JOBS=1000 LIMIT=50 PACK=1 bash scripts/bench-slurm.sh   # starts its own Slurm
#   … bash scripts/bench-slurm.sh --running                            # uses $SLURM_CONF's
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
N=${N:-1000}
MAX_JOBS=${MAX_JOBS:-1000}
LIMIT=${LIMIT:-50}
PACK=${PACK:-1}
bin=${CARGO_TARGET_DIR:-target}/release/mwm-pipe
[ -x "$bin" ] || cargo build --release --locked
bin=$(realpath "$bin")
out=${OUT:-$(mktemp -d /tmp/mwm-bench-slurm.XXXXXX)}
mkdir -p "$out"
sampler=
cleanup() {
  [ -n "$sampler" ] && kill "$sampler" 2>/dev/null
  [ "${1:-}" = --running ] || slurm_stop
}
if [ "${1:-}" != --running ]; then
  source scripts/slurm-local.sh
  trap cleanup EXIT
  slurm_start "$out/slurm"
else
  trap 'cleanup --running' EXIT
  [ -n "${SLURM_CONF:-}" ] || { echo "bench-slurm: --running needs SLURM_CONF" >&2; exit 1; }
fi
cat >"$out/bench.yaml" <<EOF
name: bench_slurm
matrix:
  n: {range: [0, $N]}
executor:
  type: slurm
  array_limit: $LIMIT
  max_jobs: $MAX_JOBS
  poll: 1
  kinds: {bench-noop: {pack: $PACK}}
stages:
  noop: {kind: bench-noop, foreach: [n], params: {n: "\${n}"}}
EOF
(
  while :; do
    echo "$(squeue -h -r --me | wc -l) $(squeue -h --me | wc -l) $(squeue -h -r --me -t RUNNING | wc -l)"
    sleep 0.2
  done
) >"$out/samples" 2>/dev/null &
sampler=$!
t0=${EPOCHREALTIME/./}
MWM_PIPE_BENCH_KINDS=1 "$bin" --data "$out/data" run "$out/bench.yaml" 2>&1 \
  | while IFS= read -r line; do
      t=${EPOCHREALTIME/./}
      printf '%d.%02d %s\n' $(((t - t0) / 1000000)) $(((t - t0) % 1000000 / 10000)) "$line"
    done >"$out/run.log"
kill "$sampler" 2>/dev/null || true
wait "$sampler" 2>/dev/null || true
sampler=
submitted=$(grep -c ' submitted ' "$out/run.log" || true)
last_submit=$(grep ' submitted ' "$out/run.log" | tail -1 | cut -d' ' -f1)
first_submit=$(grep ' submitted ' "$out/run.log" | head -1 | cut -d' ' -f1)
read -r max_tasks max_records max_running < <(awk '
  { if ($1 > a) a = $1; if ($2 > b) b = $2; if ($3 > c) c = $3 }
  END { print a + 0, b + 0, c + 0 }' "$out/samples")
echo "bench-slurm: $N bench-noop instances, max_jobs $MAX_JOBS, array_limit $LIMIT, pack $PACK"
echo "CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //'), $(nproc) cores; $(sinfo -V)"
echo "run: $(tail -1 "$out/run.log" | cut -d' ' -f2-)"
echo "sbatch calls: $submitted; first submitted at ${first_submit} s, all submitted by ${last_submit} s after start"
echo "queue (sampled every 0.2 s, $(wc -l <"$out/samples") samples): at most $max_tasks tasks, $max_records job records, $max_running running"
grep -q " 0 failed" "$out/run.log" || { echo "bench-slurm: instances failed (see $out/run.log)"; exit 1; }
if [ "$max_tasks" -le "$MAX_JOBS" ]; then
  echo "queue bound held: at most $max_tasks ≤ $MAX_JOBS tasks in the queue"
else
  echo "queue bound BROKEN: $max_tasks > $MAX_JOBS tasks in the queue"
  exit 1
fi
