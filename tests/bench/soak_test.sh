#!/usr/bin/env bash
# Soak: hilbench runs a campaign of many short scenarios with -j 2 while its resident set
# and open file descriptors are sampled from /proc (with the number of scenarios finished
# at each sample, from the progress lines). Bounds:
#   - open descriptors never above 64 (each scenario's files are closed when it ends);
#   - while the scenarios run, after warm-up (from the first finished scenario to a quarter), the resident set grows by
#     at most 16 KiB per scenario (what the campaign keeps of each for its reports:
#     verdicts, events, path, load series) plus 8 MiB; with the reports of the whole
#     campaign rendered at the end it never exceeds 256 MiB;
#   - every scenario ran and has its files; the set of the campaign is whole.
#   soak_test.sh HILBENCH SOURCE_DIR
# CI runs 40 scenarios; AGV_SOAK_BENCH=1 runs 1000.
set -uo pipefail
hilbench=$1
src=$2
n=40
[ "${AGV_SOAK_BENCH:-0}" = 1 ] && n=1000
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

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
python3 - "$work/samples" "$work/out" "$n" <<'PY'
import json, os, sys
samples = [tuple(map(int, l.split())) for l in open(sys.argv[1]) if len(l.split()) == 3]
out, n = sys.argv[2], int(sys.argv[3])
assert samples, "no samples"
summary = json.load(open(f"{out}/summary.json"))
assert len(summary["scenarios"]) == n, len(summary["scenarios"])
for s in summary["scenarios"]:
    assert s["error"] == "", (s["name"], s["error"])
    for f in ("trace.bench", "trace.log", "trace.pcapng", "telemetry.lcmlog"):
        assert os.path.getsize(f"{out}/scenarios/{s['name']}/{f}") > 0, (s["name"], f)
stray = [f for _, _, fs in os.walk(out) for f in fs if ".tmp." in f or ".old." in f]
assert not stray, stray[:5]
# Warm-up starts once a scenario has finished: a sample taken while the process is still
# loading its libraries is no base to measure growth from.
warm = [kb for d, kb, _ in samples if 1 <= d < n // 4] or [next((kb for d, kb, _ in samples if d >= 1), samples[-1][1])]
running = [kb for d, kb, _ in samples if n // 4 <= d < n]  # while scenarios run
base = max(warm)
top_running = max(running or [base])
top = max(kb for _, kb, _ in samples)  # the reports of the whole campaign rendered at the end
fds = max(f for _, _, f in samples)
allowed = 8192 + 16 * (n - n // 4)
print(f"bench soak: {n} scenarios, -j 2, {len(samples)} samples; RSS warm-up max {base} kB, while running "
      f"max {top_running} kB (growth {top_running - base} kB, allowed {allowed} kB), overall max {top} kB; "
      f"open descriptors max {fds}")
assert fds <= 64, f"{fds} descriptors open"
if os.environ.get("AGV_SANITIZED"):
    print("note: under the sanitizers the resident-set bounds are not judged")
else:
    assert top_running - base <= allowed, f"resident set grew by {top_running - base} kB after warm-up"
    assert top <= 262144, f"resident set {top} kB above 256 MiB"
PY
