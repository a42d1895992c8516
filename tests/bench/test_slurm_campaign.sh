#!/usr/bin/env bash
# The paper campaign on a real one-node Slurm cluster: slurmctld and slurmd on 127.0.0.1
# with their own munged, key and configuration. scripts/slurm/campaign.sbatch runs it as
# an array job of 3 shards (sbatch --array=1-3), hilbench merge joins the shards, and the
# result must equal a run of the whole campaign in one process: the same verdicts and
# exit status, byte-identical trace.log, trace.pcapng and telemetry.lcmlog (joined and per
# scenario).
#
# Nothing outside CONF_DIR (the build tree) and one temporary folder is written; the
# daemons are the ones this script starts, stopped by their process ids on exit. Exits 77
# (ctest: skipped) with the reason when Slurm or MUNGE is not installed
# (scripts/setup --slurm installs them) or when not run as root (slurmd starts job steps
# as the submitting user, which needs root).
#
#   test_slurm_campaign.sh HILBENCH FIXTURES SBATCH_SCRIPT CONF_DIR
set -euo pipefail
[ $# -eq 4 ] || { echo "usage: $0 HILBENCH FIXTURES SBATCH_SCRIPT CONF_DIR" >&2; exit 1; }
mkdir -p "$4"
# Absolute, since the job's tasks run in another folder.
hilbench=$(realpath "$1")
fixtures=$(realpath "$2")
sbatch_script=$(realpath "$3")
conf_dir=$(realpath "$4")
campaign=$fixtures/campaigns/paper.yaml

tmp=$(mktemp -d "${TMPDIR:-/tmp}/hil-slurm.XXXXXX")
chmod 700 "$tmp"
pids=()
cluster_up=0
cleanup() {
  local rc=$?
  if [ "$cluster_up" = 1 ]; then
    # Jobs still there (sbatch timed out): cancelled, and their steps gone before slurmd.
    scancel --quiet --partition=bench 2> /dev/null || true
    for _ in $(seq 100); do [ -z "$(squeue --noheader 2> /dev/null)" ] && break; sleep 0.2; done
  fi
  if [ "${#pids[@]}" -gt 0 ]; then
    kill "${pids[@]}" 2> /dev/null || true
    wait "${pids[@]}" 2> /dev/null || true
  fi
  if [ "$rc" -ne 0 ] && [ "$rc" -ne 77 ]; then
    for f in "$tmp"/munged.log "$tmp"/slurmctld.log "$tmp"/slurmd.log "$tmp"/job-*.out; do
      [ -f "$f" ] && { echo "--- $f (last lines)"; tail -n 30 "$f"; }
    done
  fi
  rm -rf "$tmp"
  exit "$rc"
}
trap cleanup EXIT

# The job script without a cluster: task K of an array of N runs shard K/N (N given or
# the array's highest id), and what is no shard of an array is refused.
job() { env -u SLURM_ARRAY_TASK_ID -u SLURM_ARRAY_TASK_MAX -u SLURM_CPUS_PER_TASK HILBENCH=echo "$@"; }
expect_job() {
  local want=$1 got
  shift
  got=$(job "$@" 2>&1) && [ "$got" = "$want" ] || { echo "job script: '$got', expected '$want'"; exit 1; }
}
expect_refusal() {
  local want=$1 got
  shift
  if got=$(job "$@" 2>&1); then echo "job script accepted what it must refuse: $*"; exit 1; fi
  [[ "$got" == *"$want"* ]] || { echo "job script: '$got', expected '$want'"; exit 1; }
}
expect_job "run C.yaml --out $tmp/o/shard-2 --shard 2/3 -j 1 -q" \
  SLURM_ARRAY_TASK_ID=2 SLURM_ARRAY_TASK_MAX=3 "$sbatch_script" C.yaml "$tmp/o"
expect_job "run C.yaml --out $tmp/o/shard-2 --shard 2/4 -j 2 -q" \
  SLURM_ARRAY_TASK_ID=2 SLURM_ARRAY_TASK_MAX=2 SLURM_CPUS_PER_TASK=2 "$sbatch_script" C.yaml "$tmp/o" 4
expect_refusal "not a task of a job array" "$sbatch_script" C.yaml "$tmp/o"
expect_refusal "task 4 is not a shard of 1..3" SLURM_ARRAY_TASK_ID=4 SLURM_ARRAY_TASK_MAX=3 "$sbatch_script" C.yaml "$tmp/o"
expect_refusal "task 0 is not a shard of 1..3" SLURM_ARRAY_TASK_ID=0 SLURM_ARRAY_TASK_MAX=3 "$sbatch_script" C.yaml "$tmp/o"

skip() { echo "SKIPPED: $*"; exit 77; }
for cmd in munged mungekey slurmctld slurmd sbatch sinfo squeue scancel; do
  command -v "$cmd" > /dev/null || skip "$cmd not found (Debian packages slurm-wlm and munge: scripts/setup --slurm)"
done
[ "$(id -u)" -eq 0 ] || skip "slurmd must run as root to start job steps"

# Free TCP ports on the loopback for slurmctld and slurmd, so that several builds on one
# machine do not collide (the kernel picks them; the probe closes them again).
read -r ctld_port slurmd_port < <(python3 -c '
import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(("127.0.0.1", 0))
print(*[x.getsockname()[1] for x in s])')

# MUNGE: a fresh key and a daemon on a socket of our own.
mungekey --create --keyfile="$tmp/munge.key"
munged --foreground --force --key-file="$tmp/munge.key" --socket="$tmp/munge.socket" \
  --pid-file="$tmp/munged.pid" --log-file="$tmp/munged.log" --seed-file="$tmp/munged.seed" > /dev/null 2>&1 &
pids+=($!)
for _ in $(seq 100); do [ -S "$tmp/munge.socket" ] && break; sleep 0.1; done
[ -S "$tmp/munge.socket" ] || { echo "munged did not create its socket"; exit 1; }

mkdir -p "$tmp/state" "$tmp/spool"
host=$(hostname -s)
cpus=$(nproc)
cat > "$conf_dir/slurm.conf" << EOF
# A one-node cluster for tests/bench/test_slurm_campaign.sh (written by it).
ClusterName=hilbench-test
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$tmp/munge.socket
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
PlugStackConfig=$conf_dir/plugstack.conf
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SwitchType=switch/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
KillWait=5
NodeName=hilnode NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=bench Nodes=hilnode Default=YES MaxTime=10 State=UP
EOF
: > "$conf_dir/plugstack.conf"  # no SPANK plugins (not the machine's /etc/slurm one)
export SLURM_CONF=$conf_dir/slurm.conf

# In the foreground (-D) so that $! is the daemon; each logs to its file in $tmp.
slurmctld -D -i > /dev/null 2>&1 &
pids+=($!)
cluster_up=1
slurmd -D -N hilnode > /dev/null 2>&1 &
pids+=($!)
state=""
for _ in $(seq 600); do
  state=$(sinfo --noheader --nodes=hilnode --format=%T 2> /dev/null || true)
  [ "$state" = idle ] && break
  sleep 0.1
done
[ "$state" = idle ] || { echo "the node did not come up (state '${state}')"; exit 1; }

# The whole campaign in one process, and the same as 3 shards of a job array.
set +e
"$hilbench" run "$campaign" --out "$tmp/one" -j 2 -q > "$tmp/one.table"
one_rc=$?
timeout 300 sbatch --wait --quiet --array=1-3 --chdir="$tmp" --output="$tmp/job-%A_%a.out" \
  --export="ALL,HILBENCH=$hilbench" "$sbatch_script" "$campaign" "$tmp/shards"
array_rc=$?
set -e
case "$one_rc" in 0 | 2 | 3) ;; *) echo "one-process run: exit $one_rc"; cat "$tmp/one.table"; exit 1 ;; esac
[ "$array_rc" -eq "$one_rc" ] || { echo "array job: exit $array_rc, one process: $one_rc"; exit 1; }
for k in 1 2 3; do
  [ -f "$tmp/shards/shard-$k/summary.json" ] || { echo "shard $k wrote no summary.json"; exit 1; }
done

set +e
"$hilbench" merge "$tmp"/shards/shard-{1,2,3} --out "$tmp/merged" > "$tmp/merged.table"
merge_rc=$?
set -e
[ "$merge_rc" -eq "$one_rc" ] || { echo "merge: exit $merge_rc, one process: $one_rc"; exit 1; }

# Verdicts: per scenario, and per criterion with its measured value and evidence; then
# the whole summary.json but for what the wall clock or the sharding decides.
verdicts() {
  python3 - "$1" << 'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
print("campaign", s["verdict"])
for sc in s["scenarios"]:
    print(sc["name"], sc["verdict"], sc["error"])
    for c in sc["criteria"]:
        print(" ", c["criterion"], c["verdict"], json.dumps(c["measured"]), c["evidence"])
WALL = {"wall_s", "real_time_factor", "host_timing"}
def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if k not in WALL}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v
del s["shard"]
print(json.dumps(strip(s), sort_keys=True))
EOF
}
# same_results ONE OTHER: the verdicts and summaries agree and every trace and telemetry
# file (joined and per scenario) is byte-identical; says what differs otherwise.
same_results() {
  local one=$1 other=$2 scenarios rel
  verdicts "$one/summary.json" > "$one.verdicts" || return 1
  verdicts "$other/summary.json" > "$other.verdicts" || return 1
  [ "$(grep -c '^ ' "$one.verdicts")" -gt 0 ] || { echo "no criteria in $one/summary.json"; return 1; }
  diff -u "$one.verdicts" "$other.verdicts" > "$other.diff" || {
    head -n 20 "$other.diff"
    echo "summaries differ"
    return 1
  }
  scenarios=$(python3 -c 'import json,sys; print(*[s["name"] for s in json.load(open(sys.argv[1]))["scenarios"]])' \
    "$one/summary.json")
  compared=0
  for f in trace.log trace.pcapng telemetry.lcmlog; do
    for rel in "$f" $(for s in $scenarios; do echo "scenarios/$s/$f"; done); do
      [ -s "$one/$rel" ] || { echo "$one: $rel missing or empty"; return 1; }
      cmp "$one/$rel" "$other/$rel" || { echo "$rel differs"; return 1; }
      compared=$((compared + 1))
    done
  done
}
same_results "$tmp/one" "$tmp/merged" || { echo "one process and the merged shards differ"; exit 1; }
verdict_lines=$(wc -l < "$tmp/one.verdicts")
files_compared=$compared

# The comparison fails where it must: one frame less in one scenario's trace, and one
# criterion's verdict changed in the summary.
cp -r "$tmp/merged" "$tmp/short"
sed -i '$d' "$tmp/short/scenarios/nominal/trace.log"
if same_results "$tmp/one" "$tmp/short" > "$tmp/short.out" 2>&1; then
  echo "a trace with one frame less compared equal"
  exit 1
fi
grep -qx "scenarios/nominal/trace.log differs" "$tmp/short.out" || { cat "$tmp/short.out"; exit 1; }
cp -r "$tmp/merged" "$tmp/flipped"
python3 - "$tmp/flipped/summary.json" << 'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
c = s["scenarios"][0]["criteria"][0]
c["verdict"] = "fail" if c["verdict"] == "pass" else "pass"
json.dump(s, open(sys.argv[1], "w"))
EOF
if same_results "$tmp/one" "$tmp/flipped" > "$tmp/flipped.out" 2>&1; then
  echo "a summary with one verdict changed compared equal"
  exit 1
fi
grep -qx "summaries differ" "$tmp/flipped.out" || { cat "$tmp/flipped.out"; exit 1; }

echo "slurm: 3 array tasks merged (exit status $one_rc as one process); verdicts equal ($verdict_lines lines)," \
  "$files_compared files byte-identical; a shortened trace and a changed verdict are caught"
