#!/usr/bin/env bash
# hilbench run --pace with real-time scheduling, end to end: what was asked for, got and
# refused is in summary.json (host_timing) and on stderr. Obtained as root (or with
# RLIMIT_RTPRIO >= 10); refused when run as an unprivileged user with RLIMIT_RTPRIO 0
# (setpriv and prlimit, util-linux), where the run still passes and says why.
# Usage: test_hilbench_realtime.sh HILBENCH FIXTURES
set -euo pipefail
hilbench=$1 fixtures=$2
tmp=$(mktemp -d)
chmod 0777 "$tmp"
trap 'rm -rf "$tmp"' EXIT
field() {  # field SUMMARY KEY: host_timing.KEY of the first scenario, as JSON
  python3 -c 'import json,sys; print(json.dumps(json.load(open(sys.argv[1]))["scenarios"][0]["host_timing"][sys.argv[2]]))' "$1" "$2"
}

# run asks for no real-time policy unless told: a paced run at the default policy.
"$hilbench" run "$fixtures/campaigns/smoke.yaml" --out "$tmp/default" --pace 20 -j 2 2>"$tmp/default.err" >/dev/null
[ "$(field "$tmp/default/summary.json" scheduling_requested)" = '"mlockall, timer slack 1 ns"' ] \
  || { echo "FAIL: run's default request: $(field "$tmp/default/summary.json" scheduling_requested)"; exit 1; }

[ "$(field "$tmp/default/summary.json" pacer_wait)" = '"sleep"' ] \
  || { echo "FAIL: run's default pacer wait: $(field "$tmp/default/summary.json" pacer_wait)"; exit 1; }
[ "$(field "$tmp/default/summary.json" pacer_spin_ms)" = '0.0' ] \
  || { echo "FAIL: a sleeping pacer spun: $(field "$tmp/default/summary.json" pacer_spin_ms)"; exit 1; }

# --pace 20: the smoke campaign's two scenarios in about a second, paced, with the hybrid
# wait (sleep to a margin, spin to the deadline).
"$hilbench" run "$fixtures/campaigns/smoke.yaml" --out "$tmp/got" --pace 20 -j 2 --sched fifo --pacer-wait hybrid \
  2>"$tmp/got.err" >/dev/null
grep -q "^hilbench: real-time scheduling: asked for SCHED_FIFO priority 10 (firmware 11), mlockall, timer slack 1 ns; got .*; pacer wait hybrid$" "$tmp/got.err" \
  || { echo "FAIL: no scheduling line on stderr:"; cat "$tmp/got.err"; exit 1; }
[ "$(field "$tmp/got/summary.json" pacer_wait)" = '"hybrid"' ] || { echo "FAIL: pacer_wait"; exit 1; }
python3 -c 'import json,sys; h=json.load(open(sys.argv[1]))["scenarios"][0]["host_timing"]; sys.exit(0 if h["pacer_spin_ms"] > 0 and h["pacer_margin_us"] > 0 else 1)' \
  "$tmp/got/summary.json" || { echo "FAIL: the hybrid wait did not spin: $(field "$tmp/got/summary.json" pacer_spin_ms)"; exit 1; }
# Without a real-time policy the hybrid wait would spin in a SCHED_OTHER share: it sleeps.
"$hilbench" run "$fixtures/campaigns/smoke.yaml" --out "$tmp/other" --pace 20 -j 2 --pacer-wait hybrid \
  2>"$tmp/other.err" >/dev/null
grep -qxF "hilbench: pacer wait hybrid needs a real-time policy; sleeping instead" "$tmp/other.err" \
  || { echo "FAIL: no fallback line:"; cat "$tmp/other.err"; exit 1; }
[ "$(field "$tmp/other/summary.json" pacer_wait)" = '"sleep"' ] || { echo "FAIL: hybrid without a policy"; exit 1; }
rc=0
"$hilbench" run "$fixtures/campaigns/smoke.yaml" --out "$tmp/bad" --pacer-wait spin 2>"$tmp/bad.err" >/dev/null || rc=$?
[ $rc = 1 ] && grep -q "pacer-wait" "$tmp/bad.err" || { echo "FAIL: --pacer-wait spin exited $rc"; cat "$tmp/bad.err"; exit 1; }
[ "$(field "$tmp/got/summary.json" scheduling_requested)" = '"SCHED_FIFO priority 10 (firmware 11), mlockall, timer slack 1 ns"' ] \
  || { echo "FAIL: scheduling_requested"; exit 1; }
if [ "$(id -u)" = 0 ]; then
  case "$(field "$tmp/got/summary.json" bench_scheduling)" in
    '"SCHED_FIFO priority 10, CPUs '*) ;;
    *) echo "FAIL: root did not get SCHED_FIFO: $(field "$tmp/got/summary.json" bench_scheduling)"; exit 1 ;;
  esac
  # (mlockall is refused under AddressSanitizer, and says so; the policy never is for root)
  if field "$tmp/got/summary.json" scheduling_refused | grep -q SCHED_FIFO; then echo "FAIL: FIFO refused as root"; exit 1; fi
fi

# Refused: an unprivileged user with RLIMIT_RTPRIO 0. The run goes on under SCHED_OTHER.
if ! command -v setpriv >/dev/null || ! command -v prlimit >/dev/null || [ "$(id -u)" != 0 ]; then
  echo "refusal by an unprivileged user: needs root with setpriv and prlimit; covered by test_bench_io RtScheduling"
  exit 0
fi
rc=0
prlimit --rtprio=0 setpriv --reuid=65534 --regid=65534 --clear-groups \
  "$hilbench" run "$fixtures/campaigns/smoke.yaml" --out "$tmp/refused" --pace 20 -j 2 --sched fifo --no-mlockall \
  2>"$tmp/refused.err" >/dev/null || rc=$?
[ $rc = 0 ] || { echo "FAIL: refused run exited $rc"; cat "$tmp/refused.err"; exit 1; }
expect='hilbench: refused: SCHED_FIFO priority 10: sched_setscheduler: Operation not permitted (RLIMIT_RTPRIO is 0, priority 10 needs at least 10, and the process lacks CAP_SYS_NICE)'
grep -qxF "$expect" "$tmp/refused.err" || { echo "FAIL: expected '$expect' in:"; cat "$tmp/refused.err"; exit 1; }
case "$(field "$tmp/refused/summary.json" bench_scheduling)" in
  '"SCHED_OTHER nice '*) ;;
  *) echo "FAIL: refused run: $(field "$tmp/refused/summary.json" bench_scheduling)"; exit 1 ;;
esac
field "$tmp/refused/summary.json" scheduling_refused | grep -qF 'RLIMIT_RTPRIO is 0' \
  || { echo "FAIL: summary.json does not carry the refusal"; exit 1; }
echo "real-time scheduling: obtained as root, refused with its cause for an unprivileged user"
