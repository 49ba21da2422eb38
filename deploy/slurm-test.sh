#!/usr/bin/env bash
# Runs deploy/slurm/ on a real one-node Slurm cluster on this machine
# (deploy/run-tests.sh runs it): a generated slurm.conf, slurmctld and slurmd
# with their state, spool, logs and pid files under a temporary directory and
# ports of their own, munged (started as the munge user if none runs), all
# stopped at the end. Then deploy/slurm/submit.sh submits a sweep as an
# array of shards and the merge job after it, and the merged trials.csv and
# windows.csv must equal an unsharded run of the same spec, row for row
# (apart from trials.csv's wall_s, the one column the spec does not fix).
# Then submit.sh --factorial runs a small factorial (2 runs per setting) in
# 2 shards, and its merge job must write FACTORIAL.md.
#
#   deploy/slurm-test.sh [--paper] [BUILD_DIR]     (default: build)
#
# Without --paper: a small spec (20 trials of 300 ticks, 3 shards; what CI
# runs). With --paper: the paper's full spec (deploy/sweeps/paper.txtpb, 915
# trials of 1000 ticks) in 4 shards, timed.
# Needs root (slurmd, munged) and Debian's slurm-wlm and munge
# (deploy/install-deps.sh --tests). Exits 77 with the reason where they
# are missing or cannot run here.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
repo=$PWD
paper=0
if [ "${1:-}" = --paper ]; then paper=1; shift; fi
build=${1:-build}
umwelt=$(cd "$build/bin" 2>/dev/null && pwd)/umwelt
skip() { echo "slurm-test: SKIPPED: $*" >&2; exit 77; }
die() { echo "slurm-test: FAILED: $*" >&2; exit 1; }
say() { printf 'slurm-test: %s\n' "$*"; }
[ -x "$umwelt" ] || die "no $build/bin/umwelt; build it first (cmake --build --preset main)"
for p in slurmctld slurmd sbatch squeue scontrol sinfo munged; do
  command -v "$p" >/dev/null 2>&1 || PATH=$PATH:/usr/sbin command -v "$p" >/dev/null 2>&1 ||
    skip "no $p; install Debian's slurm-wlm and munge (deploy/install-deps.sh --tests)"
done
export PATH=$PATH:/usr/sbin
[ "$(id -u)" -eq 0 ] || skip "a local Slurm cluster needs root (slurmd, munged); run as root"

tmp=$(mktemp -d "${TMPDIR:-/tmp}/umwelt-slurm.XXXXXX")
chmod 755 "$tmp"
started_munged=
cleanup() {
  set +e
  for d in slurmd slurmctld; do
    if [ -f "$tmp/$d.pid" ]; then
      pid=$(cat "$tmp/$d.pid")
      kill "$pid" 2>/dev/null
      for _ in $(seq 1 20); do kill -0 "$pid" 2>/dev/null || break; sleep 0.5; done
      kill -9 "$pid" 2>/dev/null
    fi
  done
  if [ -n "$started_munged" ]; then kill "$started_munged" 2>/dev/null; fi
  rm -rf "$tmp"
}
trap cleanup EXIT

# --- munge -------------------------------------------------------------------
munge_socket=/run/munge/munge.socket.2
if ! munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1; then
  id munge >/dev/null 2>&1 || skip "munge is not running and there is no munge user (apt-get install munge)"
  [ -f /etc/munge/munge.key ] ||
    die "munge is not running and has no key (/etc/munge/munge.key): make one with mungekey --create (as the munge user)"
  say "munge is not running; starting munged as the munge user"
  install -d -o munge -g munge -m 0755 /run/munge
  install -d -o munge -g munge -m 0700 /var/log/munge
  install -d -o munge -g munge -m 0711 /var/lib/munge
  runuser -u munge -- munged --pid-file=/run/munge/munged.pid >"$tmp/munged.out" 2>&1 ||
    { cat "$tmp/munged.out" >&2; die "munged does not start (above; its log is /var/log/munge/munged.log)"; }
  started_munged=$(cat /run/munge/munged.pid)
  munge -n </dev/null | unmunge >/dev/null ||
    die "munge is not running: munged started but a credential does not decode (see /var/log/munge/munged.log)"
fi

# --- the cluster ---------------------------------------------------------------
host=$(hostname -s)
cpus=$(nproc)
mem=$(awk '/^MemTotal:/{print int($2 / 1024 * 0.9)}' /proc/meminfo)
free_port() { /usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("", 0)); print(s.getsockname()[1])'; }
ctld_port=$(free_port)
slurmd_port=$(free_port)
mkdir -p "$tmp/state" "$tmp/spool" "$tmp/work"
export SLURM_CONF=$tmp/slurm.conf
# The daemons talk over 127.0.0.1, named in the config: a fresh root's
# /etc/hosts may not name this host, and a one-node cluster needs no name
# resolution.
cat >"$SLURM_CONF" <<EOF
ClusterName=umwelt-test
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
AuthType=auth/munge
AuthInfo=socket=$munge_socket
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MinJobAge=3600
NodeName=$host NodeAddr=127.0.0.1 NodeHostname=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -f "$SLURM_CONF" >"$tmp/slurmctld.out" 2>&1 || { cat "$tmp/slurmctld.out" "$tmp/slurmctld.log" >&2; die "slurmctld does not start"; }
slurmd -f "$SLURM_CONF" -N "$host" >"$tmp/slurmd.out" 2>&1 || { cat "$tmp/slurmd.out" "$tmp/slurmd.log" >&2; die "slurmd does not start"; }
# Within a minute, or the log lines that say why not. Each query is bounded
# too: a client that cannot reach the controller retries for long.
alive() { [ ! -s "$tmp/$1.pid" ] || kill -0 "$(cat "$tmp/$1.pid")" 2>/dev/null; }
why_not() {
  grep -hiE 'error|fatal|unable|refused|resolve' "$tmp/slurmctld.log" "$tmp/slurmd.log" 2>/dev/null | tail -n 15 >&2 ||
    tail -n 20 "$tmp/slurmctld.log" "$tmp/slurmd.log" >&2
  grep -qi munge "$tmp/slurmctld.log" "$tmp/slurmd.log" 2>/dev/null &&
    echo "slurm-test: the logs mention munge: is munged running (munge -n | unmunge)?" >&2
  return 0
}
state=
up_by=$((SECONDS + 60))
while [ "$SECONDS" -lt "$up_by" ]; do
  state=$(timeout 5 sinfo -h -n "$host" -o %t 2>/dev/null || true)
  case "$state" in idle*) break ;; esac
  for d in slurmctld slurmd; do
    alive "$d" || { why_not; die "$d has exited (log lines above)"; }
  done
  sleep 1
done
case "$state" in
  idle*) ;;
  *)
    why_not
    die "the node $host is '${state:-not known}', not idle, after 60 s (log lines above)"
    ;;
esac
say "a one-node cluster on $host ($cpus CPUs, ports $ctld_port/$slurmd_port): $(sinfo -h -o '%P %a %D %t')"

# --- the spec -------------------------------------------------------------------
if [ "$paper" = 1 ]; then
  spec=$repo/deploy/sweeps/paper.txtpb
  shards=4
  limit=$((6 * 3600))
else
  spec=$tmp/small.txtpb
  shards=3
  limit=900
  cat >"$spec" <<'EOF'
# A small sweep for the test: both agents, 20 trials of 300 ticks.
name: "slurm test"
repetitions: 2
base_seed: 7
ticks: 300
window: 100
maze { builtin: "paper-8x10" }
arms {
  agent: AGENT_KIND_RL
  label: "rl"
  alpha { values: [0, 0.5] }
  scope { values: [2, 4, 8] }
}
arms {
  agent: AGENT_KIND_EL
  label: "el"
  alpha { values: [0, 0.5] }
  depth { values: [2, 4] }
}
EOF
fi

# --- the sharded run on Slurm, and the same spec unsharded -----------------------
job_state() { timeout 10 scontrol show job "$1" 2>/dev/null | grep -oE 'JobState=[A-Z_]+' | cut -d= -f2 | sort -u | tr '\n' ' '; }
# Submits with submit.sh ARGS..., waits for the merge job (at most $limit s)
# and sets array, merge and sharded_s; dies with the jobs' logs otherwise.
submit_and_wait() {
  local submitted ms start
  start=$(date +%s)
  submitted=$(UMWELT=$umwelt timeout 60 "$repo/deploy/slurm/submit.sh" "$@") ||
    die "deploy/slurm/submit.sh $* failed or did not return within 60 s"
  echo "  $submitted"
  array=$(sed -nE 's/^[a-z]+ array job ([0-9]+).*/\1/p' <<<"$submitted")
  merge=$(sed -nE 's/.*merge job ([0-9]+).*/\1/p' <<<"$submitted")
  if [ -z "$array" ] || [ -z "$merge" ]; then die "submit.sh did not print the two job ids"; fi
  while :; do
    ms=$(job_state "$merge")
    case "$ms" in
      "COMPLETED ") break ;;
      *FAILED* | *CANCELLED* | *TIMEOUT* | *NODE_FAIL* | *OUT_OF_MEMORY*) break ;;
    esac
    if [ $(($(date +%s) - start)) -gt "$limit" ]; then
      scancel "$array" "$merge" 2>/dev/null || true
      die "the array and merge jobs did not finish within $limit s (array: $(job_state "$array"), merge: $ms)"
    fi
    # The merge job waits forever (DependencyNeverSatisfied) if a task failed.
    if timeout 10 scontrol show job "$merge" 2>/dev/null | grep -q DependencyNeverSatisfied; then
      ms="dependency never satisfied (a shard failed)"
      break
    fi
    sleep 2
  done
  sharded_s=$(($(date +%s) - start))
  if [ "$ms" != "COMPLETED " ]; then
    tail -n 20 "$tmp"/work/umwelt-*.log >&2 2>/dev/null || true
    die "the merge job is $ms (array: $(job_state "$array"))"
  fi
  say "array job $array ($(job_state "$array")) and merge job $merge: COMPLETED in $sharded_s s"
}
cd "$tmp/work"
out=$tmp/work/sweep-out
submit_and_wait -n "$shards" "$spec" "$out"
sed 's/^/  /' "$tmp/work/umwelt-merge-$merge.log"

start=$(date +%s)
"$umwelt" sweep "$spec" --out "$tmp/whole" >"$tmp/whole.log" 2>&1 || { tail -n 20 "$tmp/whole.log" >&2; die "the unsharded sweep failed"; }
whole_s=$(($(date +%s) - start))
say "the unsharded run: $whole_s s"

# An unsharded run writes its rows as trials finish (several run at once);
# the merge sorts them by trial (then window). Compared in that order.
without_wall() {  # CSV: the file without its wall_s column, rows by trial
  awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "wall_s") w = i }
    { sep = ""; for (i = 1; i <= NF; i++) if (i != w) { printf "%s%s", sep, $i; sep = "," } print "" }' "$1" |
    { IFS= read -r header; printf '%s\n' "$header"; sort -t, -k1,1n -k2,2n; }
}
for f in trials.csv windows.csv; do
  [ -f "$out/merged/$f" ] || die "the merge wrote no $f"
  if ! diff <(without_wall "$tmp/whole/$f") <(without_wall "$out/merged/$f") >"$tmp/diff" 2>&1; then
    head -n 20 "$tmp/diff" >&2
    die "the merged $f differs from the unsharded run's (above)"
  fi
done
rows=$(($(wc -l <"$out/merged/trials.csv") - 1))
say "merged trials.csv ($rows trials) and windows.csv equal the unsharded run's, row for row (wall_s aside)"
sweep_s=$sharded_s

# --- the factorial in 2 shards of 2 runs per setting, merged: its report ----------
submit_and_wait --factorial -n 2 "$tmp/work/factorial-out" 2
report=$tmp/work/factorial-out/merged/FACTORIAL.md
[ -f "$report" ] || die "the factorial's merge wrote no FACTORIAL.md"
grep -q 'The best-fitting reading' "$report" || die "FACTORIAL.md names no best-fitting reading"
say "the factorial (2 shards, 2 runs per setting): FACTORIAL.md written by the merge in $sharded_s s"
say "passed: $shards shards on Slurm in $sweep_s s (with the merge), unsharded $whole_s s; the factorial in $sharded_s s"
