# The verdict rule of a bench run in the guest, and the live capture's completeness, sourced by guest_bench.sh and
# guest_bench_two.sh (boot-guest copies it to /work/bench_verdicts.sh). Both read the
# verdicts from /tmp/verdicts.txt (one "PASS|FAIL|INCONCLUSIVE name: ..." line each) and
# set fail=1 on a failure.
#
# Every verdict holds. Where the guest stalled the bench (an emulated CPU is slow, slower
# still under the sanitizers or on a loaded host), realtime_kept is INCONCLUSIVE and the run
# judges nothing of timing (docs/verdicts.md): then what the bench measured in its own late
# time may fail beside it, cycle_time, and with the real nodes' frames arriving seconds late
# also heartbeats_present and goal_reached (measured: one firmware under the sanitizers on a
# loaded host 94 s behind, a 2437 ms heartbeat gap; two firmwares 13 and 44 s behind on a
# host at load 12 to 18); hilbench exits 3, or 2 when one of those failed. The gateway's
# verdicts (external_node_N_running, single_supervisor, no_collision) must still pass.

# True when the bench fell behind real time (its timing verdicts are void).
bench_behind_real_time() { grep -q '^INCONCLUSIVE realtime_kept' /tmp/verdicts.txt; }

judge_bench_verdicts() {  # BENCH_EXIT_STATUS
  if bench_behind_real_time; then
    echo "note the guest kept the bench from real time: $(grep -o "realtime_kept: .*" /tmp/verdicts.txt)"
    others=$(grep '^FAIL ' /tmp/verdicts.txt | grep -v -e '^FAIL cycle_time' -e '^FAIL heartbeats_present' -e '^FAIL goal_reached')
    [ -z "$others" ] && echo "ok   no verdict failed but the timing ones" || { echo "FAIL $others"; fail=1; }
    case "$1" in 2|3) echo "ok   hilbench exit $1 with the bench behind real time" ;;
      *) echo "FAIL hilbench exit: '$1' against 2 or 3"; fail=1 ;; esac
  else
    fails=$(grep -e '^FAIL ' -e '^INCONCLUSIVE ' /tmp/verdicts.txt)
    [ -z "$fails" ] && echo "ok   every verdict passed" || { echo "FAIL $fails"; fail=1; }
    check "hilbench exit" "$1" 0
  fi
}

# True when the live capture in LIVE_DIR holds every frame the kernel received: cananalyze
# counts what the kernel dropped from its socket's full receive queue (SO_RXQ_OVFL,
# report.json "dropped_by_kernel"; measured 21 of 20253 frames with the guest starved on a
# host at load 15). Then only the count is judged, against candump's log in FILE_DIR: the
# frames received plus the dropped ones are at least candump's.
live_capture_whole() {  # LIVE_DIR FILE_DIR
  dropped=$(sed -n 's/^  "dropped_by_kernel": \([0-9]*\),*$/\1/p' "$1/report.json")
  [ "${dropped:-0}" -eq 0 ] && return 0
  live_frames=$(sed -n 's/^    "frames": \([0-9]*\),*$/\1/p' "$1/report.json" | head -n1)
  file_frames=$(sed -n 's/^    "frames": \([0-9]*\),*$/\1/p' "$2/report.json" | head -n1)
  echo "note the kernel dropped $dropped frames of the live capture: compared by count only"
  [ $((live_frames + dropped)) -ge "$file_frames" ] \
    && echo "ok   live $live_frames frames + $dropped dropped >= candump's $file_frames" \
    || { echo "FAIL live $live_frames frames + $dropped dropped < candump's $file_frames"; fail=1; }
  return 1
}
