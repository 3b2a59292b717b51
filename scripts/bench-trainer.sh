#!/usr/bin/env bash
# Times two builds of the trainer side by side on one core, interleaved, the way README "Speed"
# reports them:
#
#     bash scripts/bench-trainer.sh OLD_BINARY NEW_BINARY RUNS [CORE] > runs.txt
#     python3 scripts/bench_summary.py runs.txt
#
# Per run and build: `bench train --updates 30` without aux and with Faced Wall (env steps/s of
# the timed updates), then the Fig. 10 configuration at width 64 as a `train` of 96,000 steps
# (env steps over wall time, start-up and writing included). Each line: configuration, old|new,
# env steps/s. Run it on a quiet machine: the ratios, not the rates, carry over to other CPUs.
set -euo pipefail
old=$1 new=$2 runs=$3 core=${4:-1}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for _ in $(seq "$runs"); do
  for tag in old new; do
    bin=$old
    [ "$tag" = new ] && bin=$new
    for aux in none faced_wall; do
      v=$(taskset -c "$core" "$bin" --data "$tmp/data" bench train --updates 30 --aux "$aux" --json |
        grep -o '"env_steps_per_s":[0-9.]*' | cut -d: -f2)
      [ "$aux" = none ] && echo "control $tag $v" || echo "faced_wall $tag $v"
    done
    rm -rf "$tmp/w64"
    t0=$(date +%s.%N)
    taskset -c "$core" "$bin" train --quiet --data "$tmp/w64/data" --out "$tmp/w64/out" \
      --set width=64 --set envs=96 --set batch_size=19200 --set minibatches=16 --set total_steps=96000 >/dev/null
    t1=$(date +%s.%N)
    echo "width64 $tag $(python3 -c "print(96000 / ($t1 - $t0))")"
  done
done
