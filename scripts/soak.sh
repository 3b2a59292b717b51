#!/usr/bin/env bash
# Kill loop (issue 21, docs/reliability.md): runs a pipeline (default: the quickstart, every stage
# kind), SIGKILLs it at random moments KILLS times, then lets it finish uninterrupted, and checks
# that
#   - the finishing run exits 0 and says that it resumes,
#   - `mwm-pipe verify` finds every entry intact and nothing stray,
#   - no lock needs manual removal (no `.owner` file is left) and no temporary is left
#     (`.tmp-*` folders, `*.tmp` files, lock owner temporaries),
#   - every stored table and figure is byte-identical to an uninterrupted run's in another store.
# Prints one line per kill and a summary with the figures docs/reliability.md records.
#
#   bash scripts/soak.sh [--kills 50] [--pipeline pipelines/quickstart.yaml] [--jobs 2]
#                        [--min 0.3] [--max 8] [--seed 1] [--reference DIR] [--work DIR]
#
# --reference DIR reuses (or makes) an uninterrupted run under DIR (DIR/data, DIR/reports); the
# binary is $MWM_PIPE, else target/release/mwm-pipe (`cargo build --release` first). Needs only
# bash, coreutils and the binary.
set -euo pipefail

kills=50 pipeline=pipelines/quickstart.yaml jobs=2 min=0.3 max=8 seed=1 reference= work=
while [ $# -gt 0 ]; do
  case "$1" in
    --kills) kills=$2; shift 2 ;;
    --pipeline) pipeline=$2; shift 2 ;;
    --jobs) jobs=$2; shift 2 ;;
    --min) min=$2; shift 2 ;;
    --max) max=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    --reference) reference=$2; shift 2 ;;
    --work) work=$2; shift 2 ;;
    *) echo "soak.sh: unknown argument $1 (see the header of $0)" >&2; exit 2 ;;
  esac
done
bin=${MWM_PIPE:-target/release/mwm-pipe}
[ -x "$bin" ] || { echo "soak.sh: no binary at $bin (cargo build --release, or set MWM_PIPE)" >&2; exit 2; }
bin=$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")
[ -f "$pipeline" ] || { echo "soak.sh: no pipeline file $pipeline" >&2; exit 2; }
work=${work:-$(mktemp -d)}
reference=${reference:-$work/reference}
mkdir -p "$work"
RANDOM=$seed
fail() { echo "soak.sh: FAILED: $*" >&2; exit 1; }
mwm() { local root=$1; shift; "$bin" --data "$root/data" --reports "$root/reports" "$@"; }
# Every stored file as "hash  kind/key/name", sorted, but meta.json and the report's index.html:
# they record when they were written (and the page the pipeline file as it was named); the page's
# tables and figures are compared as files.
digest() {
  (cd "$1/data/store" && find . -path '*/.*' -prune -o -type f ! -name meta.json ! -name '*.html' -print |
    LC_ALL=C sort | xargs -r sha256sum)
}
# Random seconds in [min, max] with millisecond steps.
delay() {
  local ms_min ms_max
  ms_min=$(awk -v x="$min" 'BEGIN { printf "%d", x * 1000 }')
  ms_max=$(awk -v x="$max" 'BEGIN { printf "%d", x * 1000 }')
  local ms=$(( ms_min + (RANDOM * 32768 + RANDOM) % (ms_max - ms_min + 1) ))
  printf '%d.%03d' $((ms / 1000)) $((ms % 1000))
}

t0=$(date +%s)
if [ ! -d "$reference/data/store" ]; then
  echo "reference: uninterrupted run into $reference"
  mwm "$reference" run "$pipeline" -j "$jobs" --quiet >"$work/reference.log" 2>&1 ||
    fail "the uninterrupted run failed: $(tail -5 "$work/reference.log")"
fi
t_ref=$(date +%s)

soak=$work/soak
rm -rf "$soak"
store=$soak/data/store
interrupted=0 finished_early=0 n=0
while [ "$n" -lt "$kills" ]; do
  d=$(delay)
  # The binary itself in the background ($! is then its pid, not a subshell's).
  "$bin" --data "$soak/data" --reports "$soak/reports" run "$pipeline" -j "$jobs" --quiet \
    >"$work/attempt.log" 2>&1 &
  pid=$!
  sleep "$d"
  # Instances in progress at the kill: each has its work folder while it computes.
  busy=$(find "$store" -mindepth 2 -maxdepth 2 -name '.work-*' 2>/dev/null | wc -l)
  if kill -9 "$pid" 2>/dev/null; then
    wait "$pid" 2>/dev/null || true
    n=$((n + 1))
    interrupted=$((interrupted + busy))
    stored=$(find "$store" -mindepth 3 -maxdepth 3 -name meta.json 2>/dev/null | wc -l)
    echo "kill $n after ${d} s: $busy instances in progress, $stored entries stored"
  else
    # It finished before the kill: start over from an empty store, so kills keep landing.
    wait "$pid" || fail "a run ended on its own with an error: $(tail -5 "$work/attempt.log")"
    finished_early=$((finished_early + 1))
    echo "run finished within ${d} s before its kill: starting again from an empty store"
    rm -rf "$soak"
  fi
done
t_kills=$(date +%s)

mwm "$soak" run "$pipeline" -j "$jobs" --quiet >"$work/final.log" 2>&1 ||
  fail "the finishing run failed: $(tail -5 "$work/final.log")"
grep -q '^resuming: ' "$work/final.log" || fail "the finishing run did not say it resumes: $(cat "$work/final.log")"
t_final=$(date +%s)
mwm "$soak" verify >"$work/verify.log" 2>&1 || fail "verify: $(cat "$work/verify.log")"
left=$(find "$soak" \( -name '.tmp-*' -o -name '*.tmp' -o -name '.*.owner' -o -name '.*.owner.*' -o -name '.running-*' \) -print)
[ -z "$left" ] || fail "left behind: $left"
digest "$reference" >"$work/reference.sha256"
digest "$soak" >"$work/soak.sha256"
files=$(wc -l <"$work/soak.sha256")
[ "$files" -gt 0 ] || fail "no stored files to compare"
cmp -s "$work/reference.sha256" "$work/soak.sha256" ||
  fail "stored files differ from the uninterrupted run's: $(diff "$work/reference.sha256" "$work/soak.sha256" | head -20)"

echo "resume line: $(grep '^resuming: ' "$work/final.log")"
echo "final run: $(grep -E '^[0-9]+ ran' "$work/final.log")"
echo "verify: $(tail -1 "$work/verify.log")"
echo "soak: $n SIGKILLs ($interrupted instances in progress when killed; $finished_early runs finished before their kill), then an uninterrupted finish; $files stored files identical to the uninterrupted run's; no lock or temporary left"
echo "time: reference $((t_ref - t0)) s, kill loop $((t_kills - t_ref)) s, finishing run $((t_final - t_kills)) s"
