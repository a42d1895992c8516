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
hilbench=$1
fixtures=$2
sbatch_script=$3
conf_dir=$4
campaign=$fixtures/campaigns/paper.yaml

skip() { echo "SKIPPED: $*"; exit 77; }
for cmd in munged mungekey slurmctld slurmd sbatch sinfo scontrol scancel; do
  command -v "$cmd" > /dev/null || skip "$cmd not found (Debian packages slurm-wlm and munge: scripts/setup --slurm)"
done
[ "$(id -u)" -eq 0 ] || skip "slurmd must run as root to start job steps"

tmp=$(mktemp -d "${TMPDIR:-/tmp}/hil-slurm.XXXXXX")
chmod 700 "$tmp"
pids=()
cleanup() {
  local rc=$?
  if [ "${#pids[@]}" -gt 0 ]; then
    scancel --quiet --full --signal=KILL --name=hilbench 2> /dev/null || true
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

mkdir -p "$conf_dir" "$tmp/state" "$tmp/spool"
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
NodeName=hilnode NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=bench Nodes=hilnode Default=YES MaxTime=10 State=UP
EOF
: > "$conf_dir/plugstack.conf"  # no SPANK plugins (not the machine's /etc/slurm one)
export SLURM_CONF=$conf_dir/slurm.conf

# In the foreground (-D) so that $! is the daemon; each logs to its file in $tmp.
slurmctld -D -i > /dev/null 2>&1 &
pids+=($!)
slurmd -D -N hilnode > /dev/null 2>&1 &
pids+=($!)
state=""
for _ in $(seq 300); do
  state=$(sinfo --noheader --nodes=hilnode --format=%T 2> /dev/null || true)
  [ "$state" = idle ] && break
  sleep 0.1
done
[ "$state" = idle ] || { echo "the node did not come up (state '${state}')"; exit 1; }

# The whole campaign in one process, and the same as 3 shards of a job array.
set +e
"$hilbench" run "$campaign" --out "$tmp/one" -j 2 -q > "$tmp/one.table"
one_rc=$?
timeout 150 sbatch --wait --quiet --array=1-3 --chdir="$tmp" --output="$tmp/job-%A_%a.out" \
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
verdicts "$tmp/one/summary.json" > "$tmp/one.verdicts"
verdicts "$tmp/merged/summary.json" > "$tmp/merged.verdicts"
[ "$(grep -c '^ ' "$tmp/one.verdicts")" -gt 0 ] || { echo "no criteria in the one-process summary"; exit 1; }
diff -u "$tmp/one.verdicts" "$tmp/merged.verdicts" || { echo "summaries differ"; exit 1; }

# Traces and telemetry, byte for byte.
scenarios=$(python3 -c 'import json,sys; print(*[s["name"] for s in json.load(open(sys.argv[1]))["scenarios"]])' \
  "$tmp/one/summary.json")
compared=0
for f in trace.log trace.pcapng telemetry.lcmlog; do
  for rel in "$f" $(for s in $scenarios; do echo "scenarios/$s/$f"; done); do
    [ -s "$tmp/one/$rel" ] || { echo "one-process run: $rel missing or empty"; exit 1; }
    cmp "$tmp/one/$rel" "$tmp/merged/$rel" || { echo "$rel differs between one process and the merged shards"; exit 1; }
    compared=$((compared + 1))
  done
done
echo "slurm: 3 array tasks merged; verdicts equal ($(wc -l < "$tmp/one.verdicts") lines), $compared files byte-identical"
