#!/usr/bin/env bash
# Runs `tether study run` as real Slurm job arrays on a single-node cluster set up here, and
# compares every final dataset with a one-process run of the same spec, part file by part file
# (by the content checksum of `tether study status --json`, which covers every part's bytes).
#
# Sets up (as root): Debian's slurm-wlm and munge (installed with apt-get if missing), a munge
# key, a slurm.conf with proctrack/linuxproc, task/none, select/cons_tres and one node with this
# machine's CPUs and memory (declared with 8 CPU slots so 4 one-CPU tasks run at once), all under
# a temporary directory and on their own ports. Starts munged, slurmctld and slurmd by PID, and
# stops exactly those on exit. Scenarios:
#   A. a 4-task array started at once into one directory;
#   B. a 4-task array with one task cancelled mid-run (scancel), then the whole array cancelled,
#      and the first cancelled task resubmitted alone (it finishes the study);
#   C. a non-contiguous array, --array=1,5,7.
# Usage: scripts/slurm/test.sh  (TETHER_BIN: the binary; default target/ci/tether, built if absent)
set -euo pipefail
cd "$(dirname "$0")/../.."

if [ "$(id -u)" != 0 ]; then
  echo "scripts/slurm/test.sh: skipped: setting up Slurm needs root (run it as root, e.g. in CI)"
  exit 0
fi
start=$(date +%s)
tether=${TETHER_BIN:-$PWD/target/ci/tether}
if [ ! -x "$tether" ]; then
  cargo build --profile ci -p tether-runner
fi

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  echo "== installing slurm-wlm and munge"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null
fi

work=$(mktemp -d /tmp/tether-slurm.XXXXXX)
chmod 755 "$work"
pids=()
cleanup() {
  local rc=$?
  if [ "${#pids[@]}" -ge 3 ]; then
    # Jobs first (their slurmstepd needs slurmd to finish), then the daemons.
    SLURM_CONF=$work/slurm.conf scancel --quiet --user=root 2>/dev/null || true
    for _ in $(seq 60); do
      [ -z "$(SLURM_CONF=$work/slurm.conf squeue -h 2>/dev/null)" ] && break
      sleep 0.5
    done
  fi
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do
    kill "${pids[$i]}" 2>/dev/null || true
  done
  for p in "${pids[@]}"; do
    wait "$p" 2>/dev/null || true
  done
  if [ $rc -ne 0 ]; then
    echo "scripts/slurm/test.sh: FAILED (logs in $work)"
    tail -n 20 "$work"/*.log 2>/dev/null || true
  else
    rm -rf "$work"
  fi
}
trap cleanup EXIT

echo "== munge"
mkdir -p "$work/munge"
chmod 755 "$work/munge"
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge/munge.key"
munged -F --force --key-file="$work/munge/munge.key" --socket="$work/munge/munge.sock" \
  --pid-file="$work/munge/munged.pid" --log-file="$work/munged.log" \
  --seed-file="$work/munge/munged.seed" 2>"$work/munged.out" &
pids+=($!)
for _ in $(seq 50); do [ -S "$work/munge/munge.sock" ] && break; sleep 0.1; done

echo "== slurm.conf"
host=$(hostname -s)
node=$(slurmd -C | head -n 1 | sed -e "s/^NodeName=[^ ]*/NodeName=$host/" -e 's/CPUs=[0-9]*/CPUs=8/' \
  -e 's/SocketsPerBoard=[0-9]*/SocketsPerBoard=1/' -e 's/CoresPerSocket=[0-9]*/CoresPerSocket=8/' \
  -e 's/ThreadsPerCore=[0-9]*/ThreadsPerCore=1/')
mkdir -p "$work/state" "$work/spool" "$work/out"
cat >"$work/slurm.conf" <<EOF
ClusterName=tethertest
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
SlurmctldPort=16817
SlurmdPort=16818
AuthType=auth/munge
AuthInfo=socket=$work/munge/munge.sock
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SlurmdParameters=config_overrides
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
KillWait=5
MaxArraySize=100
$node State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$work/slurm.conf

echo "== slurmctld, slurmd"
slurmctld -D -i -f "$SLURM_CONF" >"$work/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" >"$work/slurmd.out" 2>&1 &
pids+=($!)
for i in $(seq 120); do
  state=$(sinfo -h -o %T 2>/dev/null | head -n 1 || true)
  [ "$state" = idle ] && break
  [ "$i" = 120 ] && { echo "the node never became idle (state: $state)"; exit 1; }
  sleep 0.5
done
sinfo

# 160 retrievals of 10 km with a 0.5 s step cap (about 0.2 s each), 4 per part: 40 parts.
spec=$work/study.toml
cat >"$spec" <<'EOF'
[study]
name = "slurm"
seed = 21
cases = 160
cases_per_part = 4

[base.set]
"initial.length_m" = 10000.0
"solver.max_step_s" = 0.5

[sample]
"initial.alpha_rad" = { dist = "truncated_normal", mean = -0.1, std = 0.02, lo = -0.2, hi = 0.0 }
"initial.beta_rad" = { dist = "uniform", lo = 0.0, hi = 0.2 }

[trajectories]
first = 2
sample_interval_s = 200
EOF
cat >"$work/job.sh" <<EOF
#!/bin/bash
# One array task: whatever its index, it claims whatever work is left.
"$tether" study run "$spec" --out "\$1" --quiet
echo "task \$SLURM_ARRAY_TASK_ID threads-from SLURM_CPUS_PER_TASK=\$SLURM_CPUS_PER_TASK rc \$?" >>"\$1.tasks"
EOF
chmod +x "$work/job.sh"

echo "== reference: one process"
"$tether" study run "$spec" --out "$work/ref" --quiet --threads 2
want=$("$tether" study status "$work/ref" --json | sed -n 's/.*"content_sha256": "\(.*\)".*/\1/p')
echo "reference content sha256 $want"

submit() { # DIR ARRAY -> job id
  sbatch --parsable --array="$2" -c 1 -o "$work/out/%A_%a.out" "$work/job.sh" "$1"
}
wait_job() {
  for _ in $(seq 600); do
    [ -z "$(squeue -h -j "$1" 2>/dev/null)" ] && return 0
    sleep 0.5
  done
  echo "job $1 did not finish"; exit 1
}
check() { # DIR NAME TASKS
  local got code
  set +e
  got=$("$tether" study status "$1" --json | sed -n 's/.*"content_sha256": "\(.*\)".*/\1/p')
  "$tether" study status "$1" >/dev/null
  code=$?
  set -e
  if [ "$code" != 0 ] || [ "$got" != "$want" ]; then
    echo "$2: FAILED: status exit $code, content $got (want $want)"
    "$tether" study status "$1" || true
    cat "$work"/out/*.out 2>/dev/null | tail -n 20
    exit 1
  fi
  if [ -n "${3:-}" ]; then
    local ok
    ok=$(grep -c ' rc 0$' "$1.tasks" || true)
    [ "$ok" = "$3" ] || { echo "$2: FAILED: $ok of $3 tasks exited 0"; cat "$1.tasks"; exit 1; }
  fi
  echo "$2: complete, parts byte-identical to the one-process run"
}

echo "== A: 4-task array started at once into one directory"
job=$(submit "$work/A" 0-3)
wait_job "$job"
check "$work/A" A 4

echo "== B: one task cancelled mid-run, then all; the cancelled task resubmitted alone"
job=$(submit "$work/B" 0-3)
for _ in $(seq 600); do
  n=$( (ls "$work/B/cases" 2>/dev/null || true) | wc -l)
  [ "$n" -ge 4 ] && break
  sleep 0.1
done
scancel "${job}_2"
sleep 1
scancel "$job"
wait_job "$job"
set +e
"$tether" study status "$work/B" >/dev/null 2>&1
code=$?
set -e
[ "$code" = 3 ] || { echo "B: expected an incomplete dataset (exit 3) after scancel, got $code"; exit 1; }
{ "$tether" study status "$work/B" 2>/dev/null || true; } | sed -n '2,6p'
job=$(submit "$work/B" 2)
wait_job "$job"
check "$work/B" B

echo "== C: non-contiguous array --array=1,5,7"
job=$(submit "$work/C" 1,5,7)
wait_job "$job"
check "$work/C" C 3

echo "== slurm scenarios passed in $(( $(date +%s) - start )) s"
