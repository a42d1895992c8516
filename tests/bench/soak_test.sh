#!/usr/bin/env bash
# Soak: hilbench runs a campaign of many short scenarios with -j 2 while its resident set
# and open file descriptors are sampled from /proc (with the number of scenarios finished
# at each sample, from the progress lines). The bounds are judged by soak_bounds.py, which
# states them from what the campaign must keep per finished scenario (about 2.5 KB: its
# verdicts and figures; its details wait on disk until the reports are written):
#   - open descriptors never above 64 (each scenario's files are closed when it ends);
#   - while the scenarios run, after warm-up (from the first finished scenario to a
#     quarter), the resident set grows by at most 4 KiB per scenario plus 4 MiB;
#   - with the reports of the whole campaign written (a scenario's part at a time) it never
#     exceeds the warm-up peak plus 4 KiB per scenario plus 8 MiB;
#   - every scenario ran and has its files; the set of the campaign is whole.
#   soak_test.sh HILBENCH SOURCE_DIR
# CI runs 400 scenarios (about 5 s); AGV_SOAK_BENCH=1 runs 1000; AGV_SOAK_SCENARIOS=N
# starts at N. The resident set is judged on at least 3 samples in warm-up and after
# (soak_bounds.py). On a host fast enough to finish the warm-up between fewer samples the
# judgement is inconclusive, not a verdict: the soak then runs again with twice the
# scenarios, up to 8 times the first count, and fails if it still cannot judge.
set -uo pipefail
hilbench=$1
src=$2
n=${AGV_SOAK_SCENARIOS:-400}
[ "${AGV_SOAK_BENCH:-0}" = 1 ] && n=1000
max_n=$((n * 8))
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

soak() {  # N: runs the soak of N scenarios; exit status of soak_bounds.py (3: inconclusive)
local n=$1
rm -rf "$work/out"
{
  sed -e 's/duration_s: 20/duration_s: 1.5/' -e 's/within_s: 15/within_s: 1/' -e '/^scenarios:/,$d' \
    "$src/fixtures/campaigns/smoke.yaml"
  echo "scenarios:"
  for i in $(seq 1 "$n"); do
    echo "  - {name: s$i, seed: $i}"
  done
} >"$work/soak.yaml"

"$hilbench" run "$work/soak.yaml" --out "$work/out" -j 2 >/dev/null 2>"$work/progress" &
pid=$!
: >"$work/samples"
while kill -0 "$pid" 2>/dev/null; do
  rss=$(awk '/^VmRSS:/ {print $2}' "/proc/$pid/status" 2>/dev/null)
  fds=$(ls "/proc/$pid/fd" 2>/dev/null | wc -l)
  done_n=$(grep -c '^\[' "$work/progress" 2>/dev/null)
  [ -n "$rss" ] && echo "$done_n $rss $fds" >>"$work/samples"
  sleep 0.05
done
wait "$pid"
status=$?
# Exit 2 is expected: goal_reached cannot be met in 1.5 s; the soak judges resources.
[ "$status" -eq 2 ] || [ "$status" -eq 0 ] || { echo "FAIL: hilbench exit $status"; tail "$work/progress"; exit 1; }
python3 - "$work/out" "$n" <<'PY' || exit 1
import json, os, sys
out, n = sys.argv[1], int(sys.argv[2])
summary = json.load(open(f"{out}/summary.json"))
assert len(summary["scenarios"]) == n, len(summary["scenarios"])
for s in summary["scenarios"]:
    assert s["error"] == "", (s["name"], s["error"])
    for f in ("trace.bench", "trace.log", "trace.pcapng", "telemetry.lcmlog"):
        assert os.path.getsize(f"{out}/scenarios/{s['name']}/{f}") > 0, (s["name"], f)
    # The details waited on disk while the campaign ran; the report has them all.
    assert s["path"] and s["bus_load"] and s["messages"] and s["signals"], s["name"]
stray = [f for _, _, fs in os.walk(out) for f in fs if ".tmp." in f or ".old." in f]
assert not stray, stray[:5]
PY
python3 "$(dirname "$0")/soak_bounds.py" "$work/samples" "$n"
}

while :; do
  soak "$n"
  status=$?
  [ "$status" -eq 3 ] || exit "$status"
  if [ $((n * 2)) -gt "$max_n" ]; then
    echo "FAIL: still too few samples to judge the resident set with $n scenarios"
    exit 1
  fi
  echo "inconclusive with $n scenarios; running $((n * 2))"
  n=$((n * 2))
done
