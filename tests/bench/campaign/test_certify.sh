#!/usr/bin/env bash
# hilbench certify against the two sample builds, in real time: the good build never
# fails (exit 0, verdict pass; or, on a host whose delays straddle a limit after every
# attempt, exit 3, verdict inconclusive, docs/verdicts.md) and the drift build fails
# (exit 2) for its status period alone (cycle_time); the certificate's SHA-256 of the
# build, the campaign and the DBC agree with coreutils' sha256sum, every entry has its
# measured value, limit and uncertainty, and junit.xml is written.
set -euo pipefail
hilbench=$1
good=$2
drift=$3
campaign=$4
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

field() { python3 -c "import json,sys; c=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }

set +e
"$hilbench" certify --firmware "$good" --node 2 --campaign "$campaign" --out "$tmp/good" > "$tmp/good.txt"
rc_good=$?
"$hilbench" certify --firmware "$drift" --node 2 --campaign "$campaign" --out "$tmp/drift" > "$tmp/drift.txt"
rc_drift=$?
set -e
echo "--- good build (exit $rc_good)"; cat "$tmp/good.txt"
echo "--- drift build (exit $rc_drift)"; cat "$tmp/drift.txt"

fail=0
# Under the sanitizers (AGV_SANITIZED, set by the asan test preset) the bench runs two to
# three times slower, which a real-time control loop feels: there this test looks for
# memory and undefined-behaviour errors (the sanitizers abort the run), and the good
# build's timing verdicts are judged in the ordinary build only.
sanitized=${AGV_SANITIZED:-0}
if [ "$sanitized" = 1 ]; then
  case "$rc_good" in 0|2|3) ;; *) echo "good build: exit $rc_good under the sanitizers"; fail=1 ;; esac
  echo "sanitized build: the good build's verdicts are not judged here (exit $rc_good)"
else
  # A busy host may leave the good build inconclusive (exit 3), never failed (exit 2).
  [ "$rc_good" -eq 0 ] || [ "$rc_good" -eq 3 ] || { echo "good build: exit $rc_good, expected 0 (or 3)"; fail=1; }
fi
[ "$rc_drift" -eq 2 ] || { echo "drift build: exit $rc_drift, expected 2"; fail=1; }
for d in good drift; do
  [ -s "$tmp/$d/certificate.json" ] || { echo "$d: no certificate.json"; fail=1; continue; }
  [ -s "$tmp/$d/junit.xml" ] || { echo "$d: no junit.xml"; fail=1; }
done
[ "$fail" -eq 0 ] || exit 1

if [ "$sanitized" != 1 ]; then
  v=$(field "$tmp/good/certificate.json" "c['verdict']")
  [ "$v" = pass ] || [ "$v" = inconclusive ] || { echo "good: verdict $v"; exit 1; }
  if [ "$v" = inconclusive ]; then
    # Inconclusive only after every attempt, each recorded with its verdict.
    [ "$(field "$tmp/good/certificate.json" "[a['verdict'] for a in c['attempts']]")" = "['inconclusive', 'inconclusive', 'inconclusive']" ] \
      || { echo "good: inconclusive without three inconclusive attempts"; exit 1; }
    grep -q "INCONCLUSIVE" "$tmp/good.txt" || { echo "good: console does not say INCONCLUSIVE"; exit 1; }
    grep -q '<error type="inconclusive"' "$tmp/good/junit.xml" || { echo "good: junit.xml has no inconclusive error"; exit 1; }
  fi
fi
[ "$(field "$tmp/drift/certificate.json" "c['verdict']")" = fail ] || { echo "drift: verdict not fail"; exit 1; }
# The drift build fails for its status period (cycle_time), and the good build's is judged.
field "$tmp/drift/certificate.json" "[x for x in c['failed']]" | grep -q "cycle_time" \
  || { echo "drift: the failure does not name the status period"; exit 1; }
# ... and for it alone: no other criterion failed (jitter_max is judged with its U).
[ "$(field "$tmp/drift/certificate.json" "sorted({k['criterion'] for s in c['scenarios'] for k in s['criteria'] if k['verdict']=='fail'})")" = "['cycle_time']" ] \
  || { echo "drift: failed on more than cycle_time:"; field "$tmp/drift/certificate.json" "c['failed']"; exit 1; }
# Every entry: measured, limit, uncertainty; the run's host, kernel, time and attempts.
for d in good drift; do
  field "$tmp/$d/certificate.json" "all({'measured','limit','uncertainty','verdict'} <= set(k) for s in c['scenarios'] for k in s['criteria'])" \
    | grep -qx True || { echo "$d: a certificate entry lacks measured, limit or uncertainty"; exit 1; }
  field "$tmp/$d/certificate.json" "bool(c['host']['hostname'] and c['host']['kernel'] and c['host']['written_utc'] and c['attempts'][0]['started_utc'])" \
    | grep -qx True || { echo "$d: no host, kernel or time of run"; exit 1; }
  field "$tmp/$d/certificate.json" "bool(c['scenarios'][0]['host_timing']['slices'] > 0)" | grep -qx True \
    || { echo "$d: the host's timing error was not measured"; exit 1; }
done
[ "$(field "$tmp/good/certificate.json" "c['dbc']['sha256']")" = "$(sha256sum "$(field "$tmp/good/certificate.json" "c['dbc']['path']")" | cut -d' ' -f1)" ] \
  || { echo "DBC SHA-256 disagrees with sha256sum"; exit 1; }
field "$tmp/good/certificate.json" "[k['evidence'] for s in c['scenarios'] for k in s['criteria'] if k['criterion']=='cycle_time']" \
  | grep -q "WHEEL2_STATUS" || { echo "good: WHEEL2_STATUS was not judged"; exit 1; }
# Identities, cross-checked with sha256sum.
[ "$(field "$tmp/good/certificate.json" "c['firmware']['sha256']")" = "$(sha256sum "$good" | cut -d' ' -f1)" ] \
  || { echo "firmware SHA-256 disagrees with sha256sum"; exit 1; }
[ "$(field "$tmp/drift/certificate.json" "c['firmware']['sha256']")" = "$(sha256sum "$drift" | cut -d' ' -f1)" ] \
  || { echo "drift SHA-256 disagrees with sha256sum"; exit 1; }
[ "$(field "$tmp/good/certificate.json" "c['campaign']['sha256']")" = "$(sha256sum "$campaign" | cut -d' ' -f1)" ] \
  || { echo "campaign SHA-256 disagrees with sha256sum"; exit 1; }
# The certify page: the build's and the campaign's hashes, every attempt, the periods of
# the build's messages against their cycle times.
for d in good drift; do
  fw=$good; [ $d = drift ] && fw=$drift
  grep -q "<code id=\"build-sha256\">$(sha256sum "$fw" | cut -d' ' -f1)</code>" "$tmp/$d/report.html" \
    || { echo "$d: report.html lacks the build's SHA-256"; exit 1; }
  grep -q "<code id=\"campaign-sha256\">$(sha256sum "$campaign" | cut -d' ' -f1)</code>" "$tmp/$d/report.html" \
    || { echo "$d: report.html lacks the campaign's SHA-256"; exit 1; }
  attempts=$(field "$tmp/$d/certificate.json" "len(c['attempts'])")
  [ "$(grep -o '<td data-sort="20[0-9][0-9]-[0-9][0-9]-[0-9][0-9]T' "$tmp/$d/report.html" | wc -l)" = "$attempts" ] \
    || { echo "$d: report.html does not list the $attempts attempts"; exit 1; }
  grep -q 'cert-WHEEL2_STATUS' "$tmp/$d/report.html" || { echo "$d: no period plot of WHEEL2_STATUS"; exit 1; }
done
grep -q "<failure" "$tmp/drift/junit.xml" || { echo "drift: junit.xml has no failure"; exit 1; }
if [ "$sanitized" != 1 ] && grep -q "<failure" "$tmp/good/junit.xml"; then echo "good: junit.xml has a failure"; exit 1; fi

# A firmware that does not exist: exit 1 and a message, no certificate.
set +e
"$hilbench" certify --firmware "$tmp/none" --node 2 --campaign "$campaign" --out "$tmp/none-out" 2> "$tmp/err"
rc=$?
set -e
[ "$rc" -eq 1 ] && grep -q "no such file" "$tmp/err" || { echo "missing firmware: exit $rc"; cat "$tmp/err"; exit 1; }
[ ! -e "$tmp/none-out/certificate.json" ] || { echo "missing firmware left a certificate"; exit 1; }
# A firmware that crashes: the node is failed with its exit status and last output.
cat > "$tmp/crash" <<'SH'
#!/bin/sh
echo "wheel firmware: panic in control loop ($1 $2)" >&2
exit 3
SH
chmod +x "$tmp/crash"
set +e
"$hilbench" certify -q --firmware "$tmp/crash" --node 2 --campaign "$campaign" --out "$tmp/crash-out" > "$tmp/crash.txt"
rc=$?
set -e
[ "$rc" -eq 2 ] || { echo "crashing firmware: exit $rc, expected 2"; cat "$tmp/crash.txt"; exit 1; }
grep "external_node_2_running" "$tmp/crash.txt" | grep "FAIL" | grep "exit status 3" | grep -q "panic in control loop (--node 2)" \
  || { echo "crash not reported with exit status and last output:"; cat "$tmp/crash.txt"; exit 1; }
# restart: true in a campaign (hilbench run): a firmware that ends after 0.3 s is started
# again, the restarts are in the events, and the node counts as running.
cat > "$tmp/short" <<'SH'
#!/bin/sh
sleep 0.3
exit 0
SH
chmod +x "$tmp/short"
cat > "$tmp/restart.yaml" <<YAML
campaign: restart
scenarios:
  - name: restarts
    world: {width_m: 10, length_m: 6}
    start: {x_m: 1.5, y_m: 3.0}
    mission: [{wait_s: 5}]
    duration_s: 1.5
    nodes:
      external:
        3: {process: ["$tmp/short", "{node}", "{bus}", "{io}"], restart: true}
YAML
"$hilbench" run -q "$tmp/restart.yaml" --out "$tmp/restart-out" > "$tmp/restart.txt"
restarts=$(field "$tmp/restart-out/summary.json" "sum('restarted' in e['what'] for e in c['scenarios'][0]['events'])")
# 1.5 s of run, 0.3 s of life (plus start-up): at least 2 restarts, and no failure.
[ "$restarts" -ge 2 ] || { echo "restart: $restarts restarts in the events"; cat "$tmp/restart-out/summary.json" | head -50; exit 1; }
field "$tmp/restart-out/summary.json" "[k['evidence'] for k in c['scenarios'][0]['criteria'] if k['criterion']=='external_node_3_running' and k['passed']]" \
  | grep -q "restarts" || { echo "restart: node 3 not judged running"; exit 1; }

echo "certify: good build passes, drift build fails on its status period"
