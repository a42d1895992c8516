# Shared by the hostile-conditions tests of both commands (tests/analyzer/hostile_test.sh,
# tests/bench/hostile_test.sh), sourced after `set -uo pipefail`: a work folder removed on
# exit (with a tmpfs mounted at $mounted unmounted first), failures counted by `fail`, and
# checks of the last command's stderr and of stray temporaries.
work=$(mktemp -d)
mounted=""
cleanup() {
  [ -n "$mounted" ] && umount "$mounted"
  rm -rf "$work"
}
trap cleanup EXIT
failures=0
fail() { echo "FAIL: $*" >&2; failures=$((failures + 1)); }
# 1 GiB of address space, so that a regression to reading a whole input fails instead of
# taking the machine. AddressSanitizer reserves terabytes for its shadow memory: under the
# sanitizers (AGV_SANITIZED) the limit is left out and the callers' time bounds alone stay.
limit_memory() { [ -n "${AGV_SANITIZED:-}" ] || ulimit -v 1048576; }
expect_err() {  # WHAT TEXT: stderr of the last command holds TEXT
  grep -qF -- "$2" "$work/err" || { fail "$1: stderr lacks '$2'"; cat "$work/err" >&2; }
}
leftovers() { find "$1" -name '*.tmp.*' -o -name '*.old.*' | head -5; }
