#!/usr/bin/env bash
# hilbench on the command line: a campaign with errors runs nothing and names line and
# key; a run writes its files; tshark reads the pcapng (LINKTYPE_CAN_SOCKETCAN) with as
# many frames as the candump log has lines; shards merge into one report.
set -euo pipefail
hilbench=$1
fixtures=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# 1. Bad campaign: exit 1, message with file:line:col and key, no output at all.
cat > "$tmp/bad.yaml" <<'YAML'
campaign: bad
scenarios:
  - name: a
    world: {width_m: 10, length_m: 6}
    start: {x_m: 1, y_m: 1}
    mission: [{go_to: [2, 2]}]
    faults: [{kind: bus_off, node: 12, at_s: 1}]
YAML
set +e
"$hilbench" run "$tmp/bad.yaml" --out "$tmp/bad-out" 2> "$tmp/err"
rc=$?
set -e
[ "$rc" -eq 1 ] || { echo "bad campaign: exit $rc, expected 1"; exit 1; }
grep -q "bad.yaml:7:.*faults\[0\].node" "$tmp/err" || { echo "no located error:"; cat "$tmp/err"; exit 1; }
[ ! -e "$tmp/bad-out" ] || { echo "a bad campaign left output"; ls -R "$tmp/bad-out"; exit 1; }

# 1b. A signal to plot that the catalogue lacks: run and check exit 1 with its place, no output.
cat > "$tmp/bad-signal.yaml" <<'YAML'
campaign: bad-signal
scenarios:
  - name: a
    world: {width_m: 10, length_m: 6}
    start: {x_m: 1, y_m: 1}
    mission: [{go_to: [2, 2]}]
    plot_signals: [TASK.Task, TASK.NoSuchSignal]
YAML
for cmd in run check; do
  set +e
  if [ $cmd = run ]; then "$hilbench" run "$tmp/bad-signal.yaml" --out "$tmp/bad-signal-out" 2> "$tmp/err"
  else "$hilbench" check "$tmp/bad-signal.yaml" > /dev/null 2> "$tmp/err"; fi
  rc=$?
  set -e
  [ "$rc" -eq 1 ] || { echo "unknown plot signal, $cmd: exit $rc, expected 1"; exit 1; }
  grep -q "bad-signal.yaml:7:31: error: scenarios\[a\].plot_signals: message TASK has no signal 'NoSuchSignal'" "$tmp/err" ||
    { echo "unknown plot signal, $cmd: no located error:"; cat "$tmp/err"; exit 1; }
done
[ ! -e "$tmp/bad-signal-out" ] || { echo "an unknown plot signal left output"; exit 1; }

# 1c. Two real nodes on one interface that the catalogue cannot tell apart: refused when
# the campaign is read (run and check), at the second node's entry, nothing written; with
# agv.dbc (IssuingNode tells TASK apart) the same campaign checks.
set +e
"$hilbench" run "$fixtures/campaigns/socketcan-two-wheels.yaml" --dbc "$fixtures/dbc/shared-status.dbc" \
  --out "$tmp/amb-out" 2> "$tmp/err"
rc=$?
"$hilbench" check "$fixtures/campaigns/socketcan-two-wheels.yaml" --dbc "$fixtures/dbc/shared-status.dbc" 2> "$tmp/err2"
rc2=$?
set -e
want="socketcan-two-wheels.yaml:21:10: error: scenarios[drive].nodes.external.3: nodes 2 and 3 are real nodes on can0: 0x062 WHEEL_STATUS may be sent by nodes 2 and 3 and carries no IssuingNode signal to tell which"
[ "$rc" -eq 1 ] && [ "$rc2" -eq 1 ] || { echo "ambiguous senders: exit $rc / $rc2, expected 1"; cat "$tmp/err" "$tmp/err2"; exit 1; }
grep -qF "$want" "$tmp/err" && grep -qF "$want" "$tmp/err2" || { echo "ambiguous senders: expected '$want'"; cat "$tmp/err" "$tmp/err2"; exit 1; }
[ ! -e "$tmp/amb-out" ] || { echo "a refused campaign left output"; exit 1; }
"$hilbench" check "$fixtures/campaigns/socketcan-two-wheels.yaml" --dbc "$fixtures/agv.dbc" > /dev/null \
  || { echo "two real nodes with agv.dbc: check failed"; exit 1; }

# 2. Misuse: exit 1.
set +e
"$hilbench" run > /dev/null 2>&1; rc=$?
set -e
[ "$rc" -eq 1 ] || { echo "misuse: exit $rc, expected 1"; exit 1; }

# 3. Two shards and a merge.
"$hilbench" run "$fixtures/campaigns/smoke.yaml" --out "$tmp/s1" --shard 1/2 -q > /dev/null
"$hilbench" run "$fixtures/campaigns/smoke.yaml" --out "$tmp/s2" --shard 2/2 -q > /dev/null
"$hilbench" merge "$tmp/s1" "$tmp/s2" --out "$tmp/all" > "$tmp/table"
for f in summary.json junit.xml report.html trace.log trace.pcapng telemetry.lcmlog; do
  [ -s "$tmp/all/$f" ] || { echo "merge: $f missing"; exit 1; }
done
grep -q '<testcase classname="smoke" name="drive"' "$tmp/all/junit.xml"
grep -q '<testcase classname="smoke" name="supervisor-crash"' "$tmp/all/junit.xml"
# The merged page is the page of one process: the same sections, plots, tables, evidence
# and excerpts (summary.json keeps what report.html draws).
"$hilbench" run "$fixtures/campaigns/smoke.yaml" --out "$tmp/one" -q > /dev/null
ids() { grep -o ' id="[^"]*"' "$1" | sort; }
if ! diff <(ids "$tmp/one/report.html") <(ids "$tmp/all/report.html") > "$tmp/ids.diff"; then
  echo "merge: report.html has other sections than one process's:"; head -20 "$tmp/ids.diff"; exit 1
fi
for what in 'class="plot"' 'class="excerpt"' 'class="failing"' 'data-detail=' 'class="marker fault"'; do
  [ "$(grep -o "$what" "$tmp/one/report.html" | wc -l)" -eq "$(grep -o "$what" "$tmp/all/report.html" | wc -l)" ] ||
    { echo "merge: report.html has another count of $what than one process's"; exit 1; }
done
grep -q 'id="s0-hist-' "$tmp/all/report.html" || { echo "merge: report.html lacks the histograms"; exit 1; }
grep -q 'id="s0-signals-0"' "$tmp/all/report.html" || { echo "merge: report.html lacks the signal plots"; exit 1; }

# 4. tshark reads the pcapng: same frame count as the candump log, CAN link type.
if command -v tshark > /dev/null; then
  lines=$(grep -c '^(' "$tmp/all/trace.log")
  packets=$(tshark -r "$tmp/all/trace.pcapng" -T fields -e frame.number 2> /dev/null | wc -l)
  [ "$lines" -eq "$packets" ] || { echo "pcapng has $packets packets, candump $lines lines"; exit 1; }
  # Identifiers as tshark decodes them equal the candump log's, frame by frame (first 200).
  tshark -r "$tmp/all/trace.pcapng" -c 200 -T fields -e can.id -e can.flags.err 2> /dev/null > "$tmp/ids"
  awk '/^\(/ && n < 200 {split($3, a, "#"); print a[1]; n++}' "$tmp/all/trace.log" > "$tmp/log_ids"
  paste "$tmp/ids" "$tmp/log_ids" | while read -r tid terr lid; do
    if [ "$terr" = "1" ] || [ "$terr" = "True" ]; then continue; fi
    [ "$tid" -eq "$((16#$lid))" ] || { echo "tshark id $tid, candump $lid"; exit 1; }
  done
fi
# 5. One run per --out: while another process holds a flock on the folder, a run fails at
#    once naming it and writes nothing; a dangling --out symbolic link is named as such.
mkdir -p "$tmp/held"
python3 -c 'import fcntl, os, sys, time
fcntl.flock(os.open(sys.argv[1], os.O_RDONLY), fcntl.LOCK_EX)
time.sleep(60)' "$tmp/held" &
holder=$!
for _ in $(seq 100); do grep -q "FLOCK.* $holder " /proc/locks 2>/dev/null && break; sleep 0.05; done
set +e
"$hilbench" run "$fixtures/campaigns/smoke.yaml" --out "$tmp/held" -q > /dev/null 2> "$tmp/err"; rc=$?
set -e
kill "$holder"; wait "$holder" 2> /dev/null || true
[ "$rc" -eq 1 ] || { echo "held --out: exit $rc, expected 1"; cat "$tmp/err"; exit 1; }
grep -qF "$tmp/held is in use by another run (pid $holder)" "$tmp/err" || { echo "held --out:"; cat "$tmp/err"; exit 1; }
[ -z "$(ls -A "$tmp/held")" ] || { echo "held --out: files written"; ls "$tmp/held"; exit 1; }
ln -s "$tmp/nowhere" "$tmp/dangling"
set +e
"$hilbench" run "$fixtures/campaigns/smoke.yaml" --out "$tmp/dangling" -q > /dev/null 2> "$tmp/err"; rc=$?
set -e
[ "$rc" -eq 1 ] || { echo "dangling --out: exit $rc, expected 1"; exit 1; }
grep -qF "is a symbolic link to $tmp/nowhere, which does not exist" "$tmp/err" || { echo "dangling --out:"; cat "$tmp/err"; exit 1; }
echo "hilbench CLI: ok"
