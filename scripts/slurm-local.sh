# A private single-node Slurm for tests and benchmarks, sourced by scripts/test-slurm.sh and
# scripts/bench-slurm.sh (needs root: slurmd runs jobs as their users).
#
#   source scripts/slurm-local.sh
#   slurm_start DIR     # munged, slurmctld, slurmd with state, spool, logs and socket in DIR
#   …                   # sbatch, squeue, mwm-pipe run --executor slurm (SLURM_CONF is exported)
#   slurm_stop          # stops the daemons it started, by their pids
#
# Everything lives in DIR, with its own munge socket and ports, so a system Slurm or munge on the
# machine is neither used nor disturbed. If the daemons cannot start, slurm_start prints why (the
# end of their logs) and returns 1: a caller fails rather than passing silently.

slurm_pids=()

slurm_fail() {
  echo "slurm-local: FAILED: $*" >&2
  local f
  for f in "$slurm_dir"/munged.log "$slurm_dir"/slurmctld.log "$slurm_dir"/slurmd.log; do
    [ -f "$f" ] && { echo "--- last lines of $f" >&2; tail -n 15 "$f" >&2; }
  done
  return 1
}

slurm_install() {
  command -v slurmctld >/dev/null && command -v slurmd >/dev/null && command -v munged >/dev/null \
    && command -v mungekey >/dev/null && return 0
  if [ "$(id -u)" != 0 ]; then
    echo "slurm-local: FAILED: Slurm and munge are not installed and installing them needs root" >&2
    return 1
  fi
  echo "slurm-local: installing slurm-wlm and munge (apt-get)" >&2
  apt-get update -q >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -q \
    --no-install-recommends slurm-wlm munge >/dev/null \
    || { echo "slurm-local: FAILED: apt-get install slurm-wlm munge" >&2; return 1; }
}

slurm_start() {
  slurm_dir=$1
  local host cpus port
  [ "$(id -u)" = 0 ] || { echo "slurm-local: FAILED: needs root (slurmd runs jobs as their users)" >&2; return 1; }
  slurm_install || return 1
  mkdir -p "$slurm_dir"/{state,spool}
  chmod 700 "$slurm_dir"
  host=$(hostname -s)
  cpus=$(nproc)
  # Ports of this instance: away from the defaults (6817/6818) a system Slurm would hold.
  port=$((20000 + RANDOM % 20000))
  mungekey -c -f -k "$slurm_dir/munge.key" || { slurm_fail "mungekey -c"; return 1; }
  munged --force -F --key-file="$slurm_dir/munge.key" --socket="$slurm_dir/munge.socket" \
    --pid-file="$slurm_dir/munged.pid" --log-file="$slurm_dir/munged.log" \
    --seed-file="$slurm_dir/munged.seed" >/dev/null 2>&1 &
  slurm_pids+=($!)
  cat >"$slurm_dir/slurm.conf" <<EOF
ClusterName=mwmtest
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$port
SlurmdPort=$((port + 1))
AuthType=auth/munge
AuthInfo=socket=$slurm_dir/munge.socket
CredType=cred/munge
StateSaveLocation=$slurm_dir/state
SlurmdSpoolDir=$slurm_dir/spool
SlurmctldPidFile=$slurm_dir/slurmctld.pid
SlurmdPidFile=$slurm_dir/slurmd.pid
SlurmctldLogFile=$slurm_dir/slurmctld.log
SlurmdLogFile=$slurm_dir/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
ReturnToService=2
SlurmdTimeout=60
NodeName=$host CPUs=$cpus State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
  export SLURM_CONF=$slurm_dir/slurm.conf
  local i
  for i in $(seq 50); do [ -S "$slurm_dir/munge.socket" ] && break; sleep 0.1; done
  [ -S "$slurm_dir/munge.socket" ] || { slurm_fail "munged did not start"; return 1; }
  slurmctld -D -i >/dev/null 2>&1 &
  slurm_pids+=($!)
  slurmd -D -N "$host" >/dev/null 2>&1 &
  slurm_pids+=($!)
  for i in $(seq 60); do
    if [ "$(sinfo -h -N -o %t 2>/dev/null)" = idle ]; then
      echo "slurm-local: node $host idle after $((i / 2)) s (Slurm $(sinfo -V | cut -d' ' -f2), $cpus CPUs)" >&2
      return 0
    fi
    sleep 0.5
  done
  slurm_fail "the node did not come up idle within 30 s (sinfo: $(sinfo -h -N -o '%N %t' 2>&1))"
}

slurm_stop() {
  local pid i
  # Jobs first (their slurmstepd would outlive slurmd), then the daemons.
  if [ -n "${SLURM_CONF:-}" ] && [ ${#slurm_pids[@]} -gt 1 ]; then
    scancel --full --me 2>/dev/null || true
    for i in $(seq 20); do [ -z "$(squeue -h --me 2>/dev/null)" ] && break; sleep 0.5; done
  fi
  for pid in "${slurm_pids[@]}"; do
    kill "$pid" 2>/dev/null || true
  done
  for pid in "${slurm_pids[@]}"; do
    wait "$pid" 2>/dev/null || true
  done
  slurm_pids=()
}
