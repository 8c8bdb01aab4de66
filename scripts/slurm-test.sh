#!/usr/bin/env bash
# Scale-out of `craneplan generate`, tested for real:
#  1. one process generates a small data set (the reference);
#  2. four concurrent `--shard I/4` processes fill one directory together, without Slurm;
#  3. a one-node Slurm cluster (Debian's slurmctld, slurmd and munge, configured here for
#     localhost, all state in a temporary folder) runs the documented job array
#     scripts/slurm/generate-array.sbatch with 4 tasks into one directory;
# and the shards, spec.json and manifest.json of 2 and 3 must be byte-identical to 1 (no
# temporary files left, every task did its own shards). Nothing in a data set depends on
# the time, the host or the number of threads, so byte identity is the test.
#
# Usage: scripts/slurm-test.sh [BINARY]   (default target/debug/craneplan)
# Needs root where Slurm is not installed yet (it installs slurmctld, slurmd, slurm-client
# and munge with apt-get). SLURM_TEST_TIMEOUT (s, default 300) bounds each wait; the
# daemons are stopped on every exit. SLURM_TEST_KEEP=1 keeps the work folder.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$PWD
start=$(date +%s)
limit=${SLURM_TEST_TIMEOUT:-300}
bin=$(realpath -e "${1:-target/debug/craneplan}" 2>/dev/null) || {
  echo "slurm-test: no binary at ${1:-target/debug/craneplan} (build it: cargo build -p craneplan-app)" >&2
  exit 1
}
recipe=$repo/scripts/slurm/generate-array.sbatch

# A small VP-STO data set: 10 shards of 1 problem, so that 4 workers get 3, 3, 2 and 2.
gen_args=(--scenario none --expert vpsto --count 10 --shard-size 1 --seed 3)
expected_shards=(3 3 2 2)

work=$(mktemp -d /tmp/craneplan-slurm-test.XXXXXX)
chmod 711 "$work"
pids=()
cleanup() {
  local rc=$?
  trap - TERM INT
  # Jobs still in the cluster (an abort): cancelled while the daemons can still end them.
  if [ -n "${SLURM_CONF:-}" ] && [ -f "${SLURM_CONF}" ] && [ -n "$(timeout 5 squeue -h 2>/dev/null)" ]; then
    timeout 5 scancel --quiet --user="$(id -un)" 2>/dev/null || true
    for _ in $(seq 50); do
      [ -z "$(timeout 5 squeue -h 2>/dev/null)" ] && break
      sleep 0.2
    done
  fi
  # Daemons and workers this script started, newest first.
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do
    kill "${pids[i]}" 2>/dev/null || true
  done
  for p in "${pids[@]}"; do
    timeout 10 tail --pid="$p" -f /dev/null 2>/dev/null || kill -9 "$p" 2>/dev/null || true
  done
  # Slurm's step daemons detach from slurmd; any left (their jobs were not cancelled in
  # time) carry this run's SLURM_CONF in their environment, which names them exactly.
  if [ -n "${SLURM_CONF:-}" ]; then
    local left=()
    mapfile -t left < <(grep -lsF -- "SLURM_CONF=$SLURM_CONF" /proc/[0-9]*/environ | cut -d/ -f3 | grep -vx "$$")
    [ ${#left[@]} -eq 0 ] || kill -9 "${left[@]}" 2>/dev/null || true
  fi
  if [ "$rc" -ne 0 ] || [ "${SLURM_TEST_KEEP:-0}" = 1 ]; then
    echo "slurm-test: work folder kept: $work" >&2
  else
    rm -rf "$work"
  fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 143' TERM INT

fail() {
  echo "slurm-test: FAILED: $*" >&2
  exit 1
}

# Show a file's last lines (on failure).
show() {
  for f in "$@"; do
    [ -f "$f" ] && { echo "--- $f" >&2; tail -n 30 "$f" >&2; }
  done
  return 0
}

# The data set in $1 must equal the reference: the same file names, each byte-identical.
same_as_reference() {
  local dir=$1 what=$2 names ref_names
  ref_names=$(cd "$work/single" && ls -A)
  names=$(cd "$dir" && ls -A)
  if [ "$names" != "$ref_names" ]; then
    diff <(echo "$ref_names") <(echo "$names") >&2 || true
    fail "$what: the files differ from the single-process run (above: < single, > $what)"
  fi
  for f in $ref_names; do
    cmp "$work/single/$f" "$dir/$f" || fail "$what: $f differs from the single-process run"
  done
  grep -q '"complete": true' "$dir/manifest.json" || fail "$what: manifest.json is not complete"
  echo "slurm-test: $what: $(echo "$names" | wc -l) files byte-identical to the single-process run"
}

# 1. The reference: one process, all threads.
t=$(date +%s)
timeout "$limit" "$bin" generate "${gen_args[@]}" --out "$work/single" >"$work/single.log" 2>&1 ||
  { show "$work/single.log"; fail "the single-process run"; }
shards=("$work"/single/shard-*.safetensors)
[ ${#shards[@]} = 10 ] || fail "the single-process run wrote ${#shards[@]} shards, not 10"
echo "slurm-test: single process: 10 shards in $(($(date +%s) - t)) s"

# 2. Four concurrent workers into one directory, without Slurm.
t=$(date +%s)
worker_pids=()
for i in 0 1 2 3; do
  timeout "$limit" "$bin" generate "${gen_args[@]}" --shard "$i/4" --threads 1 --out "$work/concurrent" \
    >"$work/concurrent-$i.log" 2>&1 &
  worker_pids+=($!)
  pids+=($!)
done
for i in 0 1 2 3; do
  wait "${worker_pids[i]}" || { show "$work/concurrent-$i.log"; fail "concurrent worker $i/4"; }
  grep -q ": ${expected_shards[i]} shard(s) generated" "$work/concurrent-$i.log" ||
    { show "$work/concurrent-$i.log"; fail "concurrent worker $i/4 did not generate its ${expected_shards[i]} shards"; }
done
pids=()
same_as_reference "$work/concurrent" "4 concurrent --shard I/4 processes ($(($(date +%s) - t)) s)"

# The recipe refuses to run outside a job array.
if out=$(env -u SLURM_ARRAY_TASK_ID bash "$recipe" "${gen_args[@]}" --out "$work/unused" 2>&1); then
  fail "the recipe ran outside a job array"
fi
grep -q "job array" <<<"$out" || fail "the recipe's message outside a job array: $out"

# 3. Slurm.
t=$(date +%s)
missing=()
for c in slurmctld slurmd sbatch munged; do
  command -v "$c" >/dev/null 2>&1 || missing+=("$c")
done
if [ ${#missing[@]} -gt 0 ]; then
  [ "$(id -u)" = 0 ] || fail "Slurm is not installed (${missing[*]} missing) and installing it needs root"
  echo "slurm-test: installing Slurm and munge from Debian (${missing[*]} missing)"
  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
    slurmctld slurmd slurm-client munge) >"$work/apt.log" 2>&1 ||
    { show "$work/apt.log"; fail "apt-get could not install slurmctld slurmd slurm-client munge"; }
fi

# munge: a key of our own and a private socket (never the machine's munged).
mkdir -p "$work/munge" "$work/state" "$work/spool" "$work/jobs"
chmod 711 "$work/munge"
head -c 1024 /dev/urandom >"$work/munge/munge.key"
chmod 400 "$work/munge/munge.key"
munged --foreground --force --socket="$work/munge/munge.sock" --key-file="$work/munge/munge.key" \
  --pid-file="$work/munge/munged.pid" --seed-file="$work/munge/munged.seed" \
  --log-file="$work/munged.log" >"$work/munged.out" 2>&1 &
pids+=($!)
for _ in $(seq 50); do [ -S "$work/munge/munge.sock" ] && break; sleep 0.1; done
[ -S "$work/munge/munge.sock" ] || { show "$work/munged.out"; fail "munged did not start"; }

# Two free ports for slurmctld and slurmd.
port_free() { ! (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }
for _ in $(seq 20); do
  port=$((20000 + RANDOM % 20000))
  port_free "$port" && port_free $((port + 1)) && break
done

# One node, localhost, as many CPUs as array tasks (config_overrides: the node takes the
# configured CPUs, so the 4 tasks run at once even on a smaller machine). No cgroups
# (linuxproc process tracking), no accounting: what runs in a container without systemd.
cpus=$(nproc)
[ "$cpus" -ge 4 ] || cpus=4
export SLURM_CONF=$work/slurm.conf
cat >"$SLURM_CONF" <<EOF
ClusterName=craneplan-test
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$work/munge/munge.sock
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SlurmdParameters=config_overrides
ReturnToService=2
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=1000 State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -D -c -i -f "$SLURM_CONF" >"$work/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -N localhost -f "$SLURM_CONF" >"$work/slurmd.out" 2>&1 &
pids+=($!)
state=
for _ in $(seq 300); do
  state=$(timeout 5 sinfo -h -N -n localhost -o %T 2>/dev/null || true)
  [ "$state" = idle ] && break
  sleep 0.2
done
[ "$state" = idle ] || {
  show "$work/slurmctld.out" "$work/slurmctld.log" "$work/slurmd.out" "$work/slurmd.log"
  fail "the Slurm node did not come up idle within 60 s (state: ${state:-none})"
}
echo "slurm-test: one-node Slurm cluster up in $(($(date +%s) - t)) s ($(sinfo -V))"

# The documented recipe, 4 tasks of one CPU, waited for.
t=$(date +%s)
export CRANEPLAN=$bin
# (In the background, waited for, so that an abort's trap runs at once.)
timeout "$limit" sbatch --wait --quiet --array=0-3 --cpus-per-task=1 --time=10 \
  --chdir="$work/jobs" --output="$work/jobs/task-%a.out" \
  "$recipe" "${gen_args[@]}" --out "$work/slurm" &
pids+=($!)
if ! wait $!; then
  show "$work"/jobs/task-*.out "$work/slurmctld.log" "$work/slurmd.log"
  fail "the Slurm job array (sbatch --wait, limit $limit s)"
fi
for i in 0 1 2 3; do
  grep -q ": ${expected_shards[i]} shard(s) generated" "$work/jobs/task-$i.out" ||
    { show "$work/jobs/task-$i.out"; fail "array task $i did not generate its ${expected_shards[i]} shards"; }
done
same_as_reference "$work/slurm" "Slurm job array of 4 tasks ($(($(date +%s) - t)) s)"
echo "slurm-test: passed in $(($(date +%s) - start)) s"
