#!/usr/bin/env bash
# hilbench under hostile conditions (issue of hostile conditions, bench side): a run whose
# set cannot be put in place leaves the whole of --out as it was (the campaign's files and
# every scenario folder, byte for byte), and so does a scenario's set in the way or a merge
# whose copy fails; two runs into one --out race
# and exactly one writes, the other fails at once naming the holder; a full disk is an I/O
# error (exit 1, errno text and path, no temporary, no verdict); files get the umask's
# mode; scenario names read back from a summary.json are checked before they become paths;
# a campaign without line ends and a catalogue without the nodes' messages are bad input; a
# scenario that did not run is not joined from what its folder holds of an earlier run.
#   hostile_test.sh HILBENCH SOURCE_DIR
set -uo pipefail
hilbench=$1
src=$2
source "$src/tests/hostile_common.sh"
expect_exit() {  # WANT WHAT COMMAND...
  local want=$1 what=$2; shift 2
  timeout 300 "$@" >"$work/out" 2>"$work/err"
  local got=$?
  [ "$got" -eq "$want" ] || { fail "$what: exit $got, expected $want"; cat "$work/out" "$work/err" >&2; }
}
set_files="summary.json junit.xml report.html trace.log trace.pcapng telemetry.lcmlog"

# A one-scenario campaign of 9 simulated seconds (the goal is reached at about 7 s), and a second one that differs from it.
sed -e 's/duration_s: 20/duration_s: 9/' -e '/^  - name: supervisor-crash/,$d' \
  "$src/fixtures/campaigns/smoke.yaml" >"$work/one.yaml"
sed -e 's/^campaign: smoke/campaign: other/' -e 's/seed: 7/seed: 8/' "$work/one.yaml" >"$work/other.yaml"

# 1. The whole of --out is replaced or nothing of it: with report.html a directory, the new
#    set cannot be put in place; the previous summary.json, junit.xml, traces and every
#    scenario folder stay, byte for byte.
expect_exit 0 "first set" "$hilbench" run "$work/one.yaml" --out "$work/set" -q
mkdir "$work/previous"
for f in $set_files; do cp "$work/set/$f" "$work/previous/$f"; done
cp -r "$work/set/scenarios" "$work/previous/scenarios"
rm "$work/set/report.html"
mkdir "$work/set/report.html"
expect_exit 1 "set in the way" "$hilbench" run "$work/other.yaml" --out "$work/set" -q
expect_err "set in the way" "report.html: Is a directory"
expect_err "set in the way" "no report written; $work/set holds the previous run"
for f in summary.json junit.xml trace.log trace.pcapng telemetry.lcmlog; do
  cmp -s "$work/set/$f" "$work/previous/$f" || fail "set in the way: $f was replaced"
done
diff -r "$work/set/scenarios" "$work/previous/scenarios" >/dev/null || fail "set in the way: a scenario folder changed"
[ -z "$(leftovers "$work/set")" ] || fail "set in the way: left $(leftovers "$work/set")"
# ... and the same run passes once the way is clear (the check above can fail).
rmdir "$work/set/report.html"
expect_exit 0 "set cleared" "$hilbench" run "$work/other.yaml" --out "$work/set" -q
grep -q '"campaign": "other"' "$work/set/summary.json" || fail "set cleared: summary.json is not the new one"
cmp -s "$work/set/trace.log" "$work/previous/trace.log" && fail "set cleared: trace.log is the old one"

# 1b. A scenario's folder is one set too (trace.bench, trace.log, trace.pcapng,
#     telemetry.lcmlog, requirements.yaml): with its last member in the way, none of the
#     others is replaced and the message says the folder holds its previous set.
scen_files="trace.bench trace.log trace.pcapng telemetry.lcmlog requirements.yaml"
sdir=$work/set/scenarios/drive
mkdir "$work/previous-drive"
for f in $scen_files; do cp "$sdir/$f" "$work/previous-drive/$f" || fail "scenario set: no $f"; done
scenario_in_the_way() {  # WHAT CAMPAIGN: a run with telemetry.lcmlog a directory fails, keeping the set
  rm "$sdir/telemetry.lcmlog"
  mkdir "$sdir/telemetry.lcmlog"
  expect_exit 1 "$1" "$hilbench" run "$2" --out "$work/set" -q
  expect_err "$1" "$sdir/telemetry.lcmlog: Is a directory"
  expect_err "$1" "no report written; $work/set holds the previous run"
  for f in trace.bench trace.log trace.pcapng requirements.yaml; do
    cmp -s "$sdir/$f" "$work/previous-drive/$f" || fail "$1: $f was replaced or removed"
  done
  grep -q '"campaign": "other"' "$work/set/summary.json" || fail "$1: summary.json was replaced"
  [ -z "$(leftovers "$work/set")" ] || fail "$1: left $(leftovers "$work/set")"
  rmdir "$sdir/telemetry.lcmlog"
  cp "$work/previous-drive/telemetry.lcmlog" "$sdir/telemetry.lcmlog"
}
scenario_in_the_way "scenario set in the way" "$work/one.yaml"
# Without bus criteria the new set has no requirements.yaml: a failure keeps the previous one
# (checked above), a normal run removes it with the rest replaced (the checks can fail).
sed -e '/bus_load_max_pct/d' -e '/no_error_passive/d' "$work/one.yaml" >"$work/no-bus.yaml"
scenario_in_the_way "scenario set without requirements in the way" "$work/no-bus.yaml"
expect_exit 0 "scenario set replaced" "$hilbench" run "$work/no-bus.yaml" --out "$work/set" -q
for f in trace.bench trace.log trace.pcapng telemetry.lcmlog; do
  [ -f "$sdir/$f" ] || fail "scenario set replaced: no $f"
  cmp -s "$sdir/$f" "$work/previous-drive/$f" && fail "scenario set replaced: $f is the old one"
done
[ -e "$sdir/requirements.yaml" ] && fail "scenario set replaced: the old requirements.yaml stayed"
sed 's/ agv / agv1 /' "$sdir/trace.log" | cmp -s - "$work/set/trace.log" ||
  fail "scenario set replaced: the joined trace.log is not the scenario's"
[ -z "$(leftovers "$work/set")" ] || fail "scenario set replaced: left $(leftovers "$work/set")"

# 2. Two runs into one --out: while one holds the folder, the other fails at once naming
#    the holder; every file of the set is the holder's; no temporary. Started together, a
#    busy host can run them one after the other (and then both rightly pass), so the second
#    starts once /proc/locks shows the first holding the folder, and the first is stopped
#    (SIGSTOP) until the second has ended.
for trial in 1 2 3; do
  held=""
  for attempt in 1 2 3 4 5; do
    rm -rf "$work/race"
    mkdir "$work/race"
    "$hilbench" run "$work/one.yaml" --out "$work/race" -q >/dev/null 2>"$work/race-a" &
    a=$!
    polls=0
    while kill -0 "$a" 2>/dev/null && [ $((polls += 1)) -le 5000 ]; do
      if grep -q "FLOCK.* $a " /proc/locks 2>/dev/null && kill -STOP "$a" 2>/dev/null; then
        # Stopped after the check, it may have let go in between: ask again.
        if grep -q "FLOCK.* $a " /proc/locks; then held=yes; break; fi
        kill -CONT "$a"
      fi
      sleep 0.002
    done
    if [ -n "$held" ]; then
      "$hilbench" run "$work/other.yaml" --out "$work/race" -q >/dev/null 2>"$work/race-b"
      rc_b=$?
      kill -CONT "$a"
    fi
    wait "$a"; rc_a=$?
    [ -n "$held" ] && break
  done
  if [ -z "$held" ]; then
    fail "race $trial: the first run was never caught holding $work/race in /proc/locks (5 attempts)"
    continue
  fi
  if [ "$rc_a" -ne 0 ] || [ "$rc_b" -ne 1 ]; then
    fail "race $trial: exits $rc_a (holder) and $rc_b (second), expected 0 and 1"
    cat "$work/race-a" "$work/race-b" >&2
    continue
  fi
  grep -qF "$work/race is in use by another run (pid $a)" "$work/race-b" ||
    { fail "race $trial: the second run does not name the holder"; cat "$work/race-b" >&2; }
  grep -q '"campaign": "smoke"' "$work/race/summary.json" || fail "race $trial: summary.json not of the holder"
  # The scenario's files are the holder's too: the joined trace is its trace on agv1.
  sed 's/ agv / agv1 /' "$work/race/scenarios/drive/trace.log" | cmp -s - "$work/race/trace.log" ||
    fail "race $trial: the joined trace.log is not the scenario's"
  [ -z "$(leftovers "$work/race")" ] || fail "race $trial: left $(leftovers "$work/race")"
done

# 3. A full disk: exit 1, the errno text and the path, no temporary, no verdict, no set.
mkdir "$work/full"
if mount -t tmpfs -o size=256k tmpfs "$work/full" 2>"$work/mount-err"; then
  mounted=$work/full
  expect_exit 1 "full disk" "$hilbench" run "$work/one.yaml" --out "$work/full/out" -q
  expect_err "full disk" "No space left on device"
  expect_err "full disk" "$work/full/out/"
  expect_err "full disk" "no report written; $work/full/out holds no run (there was none before)"
  grep -q "FAIL" "$work/out" && fail "full disk: a verdict was printed"
  [ -e "$work/full/out/scenarios" ] && fail "full disk: a scenario folder was left"
  [ -z "$(leftovers "$work/full")" ] || fail "full disk: left $(leftovers "$work/full")"
  for f in $set_files; do [ -e "$work/full/out/$f" ] && fail "full disk: $f was written"; done
  # Room for the scenario but not for the campaign's set: the set is all or nothing.
  umount "$work/full" && mounted=""
  expect_exit 0 "sizing run" "$hilbench" run "$work/one.yaml" --out "$work/size" -q
  scen_kb=$(du -sk "$work/size/scenarios" | cut -f1)
  if mount -t tmpfs -o size=$((scen_kb + 40))k tmpfs "$work/full" 2>"$work/mount-err"; then
    mounted=$work/full
    expect_exit 1 "full disk at the set" "$hilbench" run "$work/one.yaml" --out "$work/full/out" -q
    expect_err "full disk at the set" "No space left on device"
    expect_err "full disk at the set" "no report written; $work/full/out holds no run (there was none before)"
    for f in $set_files; do [ -e "$work/full/out/$f" ] && fail "full disk at the set: $f was written"; done
    [ -e "$work/full/out/scenarios" ] && fail "full disk at the set: a scenario folder was left"
    [ -z "$(leftovers "$work/full")" ] || fail "full disk at the set: left $(leftovers "$work/full")"
    umount "$work/full" && mounted=""
  fi
else
  echo "SKIP full disk: cannot mount a tmpfs ($(cat "$work/mount-err"))"
fi

# 4. Files get the mode the umask gives, with two jobs (no umask() from a thread).
(umask 077 && "$hilbench" run "$src/fixtures/campaigns/smoke.yaml" --out "$work/private" -q -j 2 >/dev/null) ||
  fail "umask 077: exit $?"
while read -r f; do
  [ "$(stat -c %a "$f")" = 600 ] || fail "umask 077: $f is $(stat -c %a "$f")"
done < <(find "$work/private" -type f)

# 5. merge reads scenario names from summary.json: a name that would be a path is refused
#    before any path is built from it.
mkdir -p "$work/evil"
python3 - "$work/set/summary.json" "$work/evil/summary.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
j["scenarios"][0]["name"] = "../../escaped"
json.dump(j, open(sys.argv[2], "w"))
PY
expect_exit 1 "merge of a path-like name" "$hilbench" merge "$work/evil" --out "$work/evil-out"
expect_err "merge of a path-like name" "scenarios[0].name: '.' at character 1 is not allowed in a scenario name"
[ -e "$work/escaped" ] && fail "merge of a path-like name: wrote outside --out"

# 6. Inputs that are not what they seem: a campaign without line ends is rejected at line 1
#    in bounded memory; a catalogue without the nodes' messages is bad input, not a FAIL.
(limit_memory; exec timeout 60 "$hilbench" check /dev/zero) >"$work/out" 2>"$work/err"
[ $? -eq 1 ] || fail "campaign /dev/zero: exit not 1"
expect_err "campaign /dev/zero" "/dev/zero:1:65537: error: a line is longer than 65536 bytes"
printf 'VERSION ""\n\nNS_ :\n\nBS_:\n\nBU_: A B\n' >"$work/empty.dbc"
expect_exit 1 "empty DBC" "$hilbench" run "$work/one.yaml" --dbc "$work/empty.dbc" --out "$work/empty-dbc" -q
expect_err "empty DBC" "$work/empty.dbc: error: the catalogue holds no messages"
[ -e "$work/empty-dbc" ] && fail "empty DBC: an output folder was made"
printf 'VERSION ""\n\nNS_ :\n\nBS_:\n\nBU_: A B\n\nBO_ 256 X: 8 A\n SG_ S : 0|8@1+ (1,0) [0|255] "" B\n' >"$work/other.dbc"
expect_exit 1 "DBC without the nodes' messages" "$hilbench" run "$work/one.yaml" --dbc "$work/other.dbc" --out "$work/other-dbc" -q
expect_err "DBC without the nodes' messages" "other.dbc: error: the catalogue lacks messages the bench's nodes send: TASK, IMU_MOTION"
# ... and the shipped catalogue passes the same check (the run above, exit 0).

# 7. A scenario that did not run has no frames in the joined traces, whatever its folder
#    holds of an earlier run: a full merge of two shards, then a partial one into the same
#    --out (supervisor-crash not run) joins only drive.
for k in 1 2; do
  expect_exit 0 "shard $k" "$hilbench" run "$src/fixtures/campaigns/smoke.yaml" --shard $k/2 --out "$work/shard$k" -q
done
expect_exit 0 "full merge" "$hilbench" merge "$work/shard1" "$work/shard2" --out "$work/merged"
grep -q ' agv2 ' "$work/merged/trace.log" || fail "full merge: no frames of supervisor-crash (agv2) joined"
[ -f "$work/merged/scenarios/supervisor-crash/trace.log" ] || fail "full merge: supervisor-crash's folder not copied"
expect_exit 2 "partial merge" "$hilbench" merge "$work/shard1" --allow-partial --out "$work/merged"
grep -q '"not run: shard 2/2 missing from the merge"' "$work/merged/summary.json" || fail "partial merge: not marked not run"
grep -q ' agv2 ' "$work/merged/trace.log" && fail "partial merge: the earlier run's supervisor-crash frames were joined"
grep -q ' agv1 ' "$work/merged/trace.log" || fail "partial merge: drive's frames are missing"
[ -z "$(leftovers "$work/merged")" ] || fail "partial merge: left $(leftovers "$work/merged")"
[ -e "$work/merged/scenarios/supervisor-crash/trace.log" ] &&
  fail "partial merge: the earlier run's supervisor-crash files stayed beside the new summary"

# 8. A merge is one set with its scenario folders: when one copy fails (a file where a
#    scenario's folder goes), the folders already copied are given up and OUT holds the
#    previous merge byte for byte; with the way clear the same merge replaces all of it.
expect_exit 0 "full merge again" "$hilbench" merge "$work/shard1" "$work/shard2" --out "$work/merged"
rm -rf "$work/previous-merge"
cp -r "$work/merged" "$work/previous-merge"
sed -e 's/seed: 7/seed: 8/' -e 's/duration_s: 20/duration_s: 5/' "$src/fixtures/campaigns/smoke.yaml" >"$work/other-smoke.yaml"
for k in 1 2; do
  expect_exit 2 "other shard $k" "$hilbench" run "$work/other-smoke.yaml" --shard $k/2 --out "$work/other$k" -q
done
rm -r "$work/merged/scenarios/supervisor-crash"
echo "in the way" >"$work/merged/scenarios/supervisor-crash"
expect_exit 1 "merge copy fails" "$hilbench" merge "$work/other1" "$work/other2" --out "$work/merged"
expect_err "merge copy fails" "$work/merged/scenarios/supervisor-crash: cannot create the folder: Not a directory"
expect_err "merge copy fails" "no report written; $work/merged holds the previous run"
rm "$work/merged/scenarios/supervisor-crash"
cp -r "$work/previous-merge/scenarios/supervisor-crash" "$work/merged/scenarios/supervisor-crash"
diff -r "$work/merged" "$work/previous-merge" >/dev/null || fail "merge copy fails: OUT changed"
expect_exit 2 "merge cleared" "$hilbench" merge "$work/other1" "$work/other2" --out "$work/merged"
for f in summary.json trace.log scenarios/drive/trace.log scenarios/supervisor-crash/trace.log; do
  cmp -s "$work/merged/$f" "$work/previous-merge/$f" && fail "merge cleared: $f is the old one"
done
[ -z "$(leftovers "$work/merged")" ] || fail "merge cleared: left $(leftovers "$work/merged")"

[ "$failures" -eq 0 ] && echo "bench hostile_test: all passed"
exit "$failures"
