#!/usr/bin/env bash
# The Slurm executor against a real single-node Slurm (started here, stopped on exit by pid):
#  1. a pipeline run locally and under `--executor slurm` gives the same store keys and table
#     hashes; the Slurm run is killed (kill -9) mid-way and re-run, and no instance is ever
#     submitted twice; a third run submits nothing;
#  2. a job that fails is reported with its Slurm log path, and the log exists;
#  3. 200 trivial instances, 4 per task, with `max_jobs: 20`: the queue never holds more than 20 of the run's
#     tasks (scripts/bench-slurm.sh measures 1,000).
# Needs root (it installs slurm-wlm and munge with apt-get when missing). Called by scripts/test.sh;
# MWM_PIPE_SKIP_SLURM=1 skips it there, loudly. PIPELINE=pipelines/quickstart.yaml runs the
# quickstart instead of the small test pipeline.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bin=${CARGO_TARGET_DIR:-target}/release/mwm-pipe
[ -x "$bin" ] || cargo build --release --locked
bin=$(realpath "$bin")
pipeline=${PIPELINE:-tests/pipelines/slurm/small.yaml}
tmp=$(mktemp -d /tmp/mwm-test-slurm.XXXXXX)
source scripts/slurm-local.sh
finish() {
  local rc=$?
  slurm_stop
  if [ "$rc" = 0 ]; then rm -rf "$tmp"; else echo "test-slurm: FAILED (files kept in $tmp)" >&2; fi
}
trap finish EXIT
fail() {
  echo "test-slurm: FAILED: $*" >&2
  exit 1
}
started=$SECONDS
slurm_start "$tmp/slurm" || fail "could not start a single-node Slurm on this machine (see above)"

name=$(sed -n 's/^name: *//p' "$pipeline" | head -1)
n_instances=$("$bin" --data "$tmp/none" plan --json "$pipeline" |
  python3 -c 'import json, sys; print(len(json.load(sys.stdin)["instances"]))')
echo "test-slurm: $pipeline ($n_instances instances) locally"
t=$SECONDS
"$bin" --data "$tmp/local" --reports "$tmp/reports-local" run "$pipeline" -j 2 --quiet
local_s=$((SECONDS - t))

echo "test-slurm: the same under --executor slurm, killed once the first instance is stored"
runs=$tmp/slurm-data/runs/$name
t=$SECONDS
"$bin" --data "$tmp/slurm-data" --reports "$tmp/reports-slurm" run "$pipeline" --executor slurm \
  >"$tmp/run1.out" 2>&1 &
run_pid=$!
for _ in $(seq 600); do
  [ -n "$(find "$tmp/slurm-data/store" -name meta.json 2>/dev/null | head -1)" ] && break
  kill -0 "$run_pid" 2>/dev/null || break
  sleep 0.1
done
kill -9 "$run_pid" 2>/dev/null || fail "the Slurm run ended before it could be killed: $(tail -3 "$tmp/run1.out")"
wait "$run_pid" 2>/dev/null || true
in_queue=$(squeue -h -r --me | wc -l)
stored=$(find "$tmp/slurm-data/store" -name meta.json | wc -l)
echo "test-slurm: killed with $stored instances stored and $in_queue tasks in the queue"

"$bin" --data "$tmp/slurm-data" --reports "$tmp/reports-slurm" run "$pipeline" --executor slurm \
  >"$tmp/run2.out" 2>&1 || fail "the re-run failed: $(tail -5 "$tmp/run2.out")"
slurm_s=$((SECONDS - t))
tail -1 "$tmp/run2.out"
if [ "$in_queue" -gt 0 ]; then
  # Either the re-run found the tasks still queued and waited for them, or (on a loaded host) they
  # finished between the kill and the re-run, which then found their outputs stored: more cached
  # instances than were stored at the kill. The exactly-once check below holds in both cases.
  cached=$(tail -1 "$tmp/run2.out" | sed -n 's/.* ran, \([0-9]*\) cached.*/\1/p')
  if grep -q "still queued from an earlier run" "$tmp/run2.out"; then
    echo "test-slurm: the re-run picked up the queued tasks"
  elif [ "${cached:-0}" -gt "$stored" ]; then
    echo "test-slurm: the queued tasks finished before the re-run ($cached cached, $stored stored at the kill)"
  else
    fail "the re-run did not pick up the $in_queue queued tasks: $(head -5 "$tmp/run2.out")"
  fi
fi
# Every instance was submitted exactly once over both runs.
python3 - "$runs/slurm" "$n_instances" <<'EOF'
import json, pathlib, sys
ids = [i for f in sorted(pathlib.Path(sys.argv[1]).glob("*.tasks"))
       for line in f.read_text().splitlines() for i, _ in json.loads(line)]
n = int(sys.argv[2])
dup = sorted({i for i in ids if ids.count(i) > 1})
assert not dup, f"submitted twice: {dup}"
assert len(ids) == n, f"{len(ids)} instances submitted, expected {n}"
print(f"test-slurm: {len(ids)} instances submitted, each once, over the killed run and its re-run")
EOF

lists=$(ls "$runs/slurm"/*.tasks | wc -l)
"$bin" --data "$tmp/slurm-data" --reports "$tmp/reports-slurm" run "$pipeline" --executor slurm \
  >"$tmp/run3.out" 2>&1 || fail "the third run failed"
grep -q "^0 ran, $n_instances cached, 0 failed" "$tmp/run3.out" || fail "third run: $(tail -1 "$tmp/run3.out")"
[ "$(ls "$runs/slurm"/*.tasks | wc -l)" = "$lists" ] || fail "the third run submitted jobs"

# Same keys, same table hashes.
python3 - "$tmp/local/store" "$tmp/slurm-data/store" <<'EOF'
import json, pathlib, sys
def entries(root):
    out = {}
    for meta in pathlib.Path(root).glob("*/*/meta.json"):
        m = json.loads(meta.read_text())
        out[f"{m['kind']}/{m['key']}"] = sorted((t["name"], t["blake3"]) for t in m["tables"])
    return out
a, b = entries(sys.argv[1]), entries(sys.argv[2])
assert a.keys() == b.keys(), f"keys differ: local only {sorted(a.keys() - b.keys())}, slurm only {sorted(b.keys() - a.keys())}"
diff = [k for k in a if a[k] != b[k]]
assert not diff, f"table hashes differ: {diff}"
tables = sum(len(v) for v in a.values())
print(f"test-slurm: local and slurm stores identical: {len(a)} keys, {tables} table hashes")
EOF
echo "test-slurm: local run ${local_s} s, slurm run (killed + re-run) ${slurm_s} s"

echo "test-slurm: a failing job is reported with its Slurm log"
cat >"$tmp/fail.yaml" <<'EOF'
name: slurm_fail
executor:
  type: slurm
  poll: 0.5
  setup: ["echo 'module: no such module gcc/99' >&2", "exit 3"]
stages:
  model: {kind: strategy-model, params: {labels: tests/fixtures/labels-small, trees: 10}}
EOF
if "$bin" --data "$tmp/fail-data" --reports "$tmp/reports-fail" run "$tmp/fail.yaml" >"$tmp/fail.out" 2>&1; then
  fail "a run with a failing job exited 0"
fi
log=$(sed -n 's/^  log: //p' "$tmp/fail.out" | head -1)
grep -q "^failed: model: Slurm job [0-9]*_0 ended FAILED (exit 3:0)" "$tmp/fail.out" \
  || fail "no failure report: $(cat "$tmp/fail.out")"
grep -q "no such module" "$log" || fail "the reported Slurm log $log is missing or does not say why"
echo "test-slurm: reported with $log"

echo "test-slurm: 200 trivial instances, 4 per task, max_jobs 20, array_limit 8"
N=200 MAX_JOBS=20 LIMIT=8 PACK=4 OUT=$tmp/bench bash scripts/bench-slurm.sh --running >"$tmp/bench.out" \
  || fail "bench: $(tail -5 "$tmp/bench.out")"
cat "$tmp/bench.out"
grep -q "^queue bound held" "$tmp/bench.out" || fail "the queue bound was not held"
echo "test-slurm: passed in $((SECONDS - started)) s"
