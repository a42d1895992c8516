#!/usr/bin/env bash
# cananalyze under hostile conditions: inputs as streams (stdin, a pipe, a FIFO), inputs
# without line ends (/dev/zero, a sparse file) rejected at line 1 in bounded memory, an
# empty catalogue, a report set that cannot be put in place (the previous set stays whole),
# a full disk (an I/O error, exit 1, no temporary left), files with the umask's mode.
#   hostile_test.sh CANANALYZE SOURCE_DIR
set -uo pipefail
tool=$1
src=$2
source "$src/tests/hostile_common.sh"
# expect_exit WANT WHAT COMMAND...: runs under limit_memory and 60 s at most.
expect_exit() {
  local want=$1 what=$2; shift 2
  (limit_memory; exec timeout 60 "$@") >"$work/out" 2>"$work/err"
  local got=$?
  [ "$got" -eq "$want" ] || { fail "$what: exit $got, expected $want"; cat "$work/out" "$work/err" >&2; }
}
trace=$src/fixtures/traces/agv-short.log
frames_of() { python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["bus"]["frames"])' "$1/report.json"; }

# The same trace from a file, from stdin, through a pipe and through a FIFO: same figures.
expect_exit 0 "file" "$tool" "$trace" --out "$work/file" -q
want=$(frames_of "$work/file")
expect_exit 0 "stdin" "$tool" - --out "$work/stdin" -q <"$trace"
[ "$(frames_of "$work/stdin")" = "$want" ] || fail "stdin: frames differ"
cat "$trace" | (limit_memory; timeout 60 "$tool" - --out "$work/pipe" -q --progress) 2>"$work/err" ||
  fail "pipe: exit $?"
[ "$(frames_of "$work/pipe")" = "$want" ] || fail "pipe: frames differ"
grep -qE "<stdin>: [0-9]+ frames" "$work/err" || fail "pipe: no progress on stderr"
for f in agv-short.log mixed-kinds.pcapng mixed-kinds.pcap agv-short.asc; do
  rm -f "$work/fifo"
  mkfifo "$work/fifo"
  cat "$src/fixtures/traces/$f" >"$work/fifo" &
  expect_exit 0 "FIFO $f" "$tool" "$work/fifo" --out "$work/fifo-out" -q
  wait
done

# No line end: rejected at line 1, quickly, in bounded memory.
expect_exit 1 "/dev/zero" "$tool" /dev/zero --out "$work/zero"
expect_err "/dev/zero" "/dev/zero:1: error: a line is longer than 65536 bytes"
[ -e "$work/zero/report.json" ] && fail "/dev/zero: a report was written"
truncate -s 2G "$work/sparse"
expect_exit 1 "sparse file" "$tool" "$work/sparse" --out "$work/sparse-out"
expect_err "sparse file" "sparse:1: error: a line is longer than 65536 bytes"
rm -f "$work/sparse"
expect_exit 1 "rta /dev/zero" "$tool" rta --dbc /dev/zero
expect_err "rta /dev/zero" "/dev/zero:1:65537: error: a line is longer than 65536 bytes"

# A catalogue without messages is an error, not "schedulable: yes".
printf 'VERSION ""\n\nNS_ :\n\nBS_:\n\nBU_: A B\n' >"$work/empty.dbc"
expect_exit 1 "rta empty DBC" "$tool" rta --dbc "$work/empty.dbc"
expect_err "rta empty DBC" "empty.dbc: error: the catalogue holds no messages"
grep -q "schedulable" "$work/out" && fail "rta empty DBC: a verdict was printed"
expect_exit 1 "analysis with empty DBC" "$tool" "$trace" --dbc "$work/empty.dbc" --out "$work/empty-dbc"
expect_err "analysis with empty DBC" "the catalogue holds no messages"

# A report set is replaced whole or not at all.
expect_exit 0 "first set" "$tool" "$trace" --out "$work/set" -q
cp "$work/set/report.json" "$work/previous.json"
cp "$work/set/junit.xml" "$work/previous.xml"
rm "$work/set/report.html"
mkdir "$work/set/report.html"  # the new set cannot be put in place
expect_exit 1 "set in the way" "$tool" "$src/fixtures/traces/agv-mixed.log" --out "$work/set" -q
expect_err "set in the way" "report.html: Is a directory"
expect_err "set in the way" "no report written; the folder holds the previous report set"
cmp -s "$work/set/report.json" "$work/previous.json" || fail "set in the way: report.json was replaced"
cmp -s "$work/set/junit.xml" "$work/previous.xml" || fail "set in the way: junit.xml was replaced"
[ -z "$(leftovers "$work/set")" ] || fail "set in the way: left $(leftovers "$work/set")"
mkdir -p "$work/none"
mkdir "$work/none/junit.xml"
expect_exit 1 "no previous set" "$tool" "$trace" --out "$work/none" -q
expect_err "no previous set" "the folder holds no report set"
[ -e "$work/none/report.json" ] && fail "no previous set: report.json was left"

# A dangling --out symbolic link is named as such.
ln -s "$work/nowhere" "$work/dangling"
expect_exit 1 "dangling --out" "$tool" "$trace" --out "$work/dangling" -q
expect_err "dangling --out" "the output folder $work/dangling is a symbolic link to $work/nowhere, which does not exist"

# One run per output folder: while another process holds a flock on DIR, a run fails at
# once naming it.
mkdir -p "$work/locked"
python3 -c 'import fcntl, os, sys, time
fcntl.flock(os.open(sys.argv[1], os.O_RDONLY), fcntl.LOCK_EX)
time.sleep(60)' "$work/locked" &
holder=$!
for _ in $(seq 100); do grep -q "FLOCK.* $holder " /proc/locks 2>/dev/null && break; sleep 0.05; done
expect_exit 1 "locked --out" "$tool" "$trace" --out "$work/locked" -q
expect_err "locked --out" "$work/locked is in use by another run (pid $holder); one run per output folder"
[ -e "$work/locked/report.json" ] && fail "locked --out: a report was written"
kill "$holder"
wait "$holder" 2>/dev/null
expect_exit 0 "released --out" "$tool" "$trace" --out "$work/locked" -q

# Reports get the mode the umask gives.
(umask 077 && "$tool" "$trace" --out "$work/private" -q) || fail "umask 077: exit $?"
for f in report.json junit.xml report.html; do
  [ "$(stat -c %a "$work/private/$f")" = 600 ] || fail "umask 077: $f is $(stat -c %a "$work/private/$f")"
done
for f in report.json junit.xml report.html; do
  [ "$(stat -c %a "$work/file/$f")" = "$(printf '%o' $((0666 & ~$(umask))))" ] || fail "umask: $f"
done

# A full disk is an I/O error: exit 1, errno text and path, no temporary, no report.
mkdir "$work/full"
if mount -t tmpfs -o size=16k tmpfs "$work/full" 2>"$work/mount-err"; then
  mounted=$work/full
  expect_exit 1 "full disk" "$tool" "$trace" --out "$work/full/out"
  expect_err "full disk" "No space left on device"
  expect_err "full disk" "no report written; the folder holds no report set"
  expect_err "full disk" "$work/full/out/"
  [ -z "$(ls -A "$work/full/out")" ] || fail "full disk: left $(ls -A "$work/full/out")"
  umount "$work/full" && mounted=""
else
  echo "SKIP full disk: cannot mount a tmpfs ($(cat "$work/mount-err"))"
fi

[ "$failures" -eq 0 ] && echo "hostile_test: all passed"
exit "$failures"
