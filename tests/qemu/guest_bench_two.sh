# Guest side of the two-real-nodes test. can0 and can1 are two SJA1000s on one emulated
# bus. The bench runs fixtures/campaigns/socketcan-two-wheels.yaml with nodes 2 and 3 on
# can0 (their plant I/O on vcan0); two sample wheel firmwares play nodes 2 and 3 on can1.
# On can1, where the firmwares' and the bench's traffic meet, cananalyze --interface
# (live) and candump (logged, then read by cananalyze) capture the same traffic. Prints
# "ok"/"FAIL" lines; the host fails on any FAIL.
set -u
IP=/usr/sbin/ip
fail=0
check() { if [ "$2" = "$3" ]; then echo "ok   $1: $2"; else echo "FAIL $1: '$2' against '$3'"; fail=1; fi; }
. /work/bench_verdicts.sh
for i in can0 can1; do $IP link set $i type can bitrate 125000 && $IP link set $i up || { echo "FAIL $i up"; exit 1; }; done
$IP link add dev vcan0 type vcan && $IP link set vcan0 up || { echo "FAIL vcan0"; exit 1; }

cananalyze --interface can1 --out /tmp/live -q > /tmp/live.txt 2>&1 & live=$!
candump -L "can1,0:0,#FFFFFFFF" > /tmp/peer.log 2> /tmp/peer.err & dump=$!
candump -L vcan0 > /tmp/io.log 2> /tmp/io.err & iodump=$!
sleep 1
wheel_node --node 2 --bus socketcan:can1 --io socketcan:vcan0 > /tmp/fw2.txt 2>&1 & fw2=$!
wheel_node --node 3 --bus socketcan:can1 --io socketcan:vcan0 > /tmp/fw3.txt 2>&1 & fw3=$!
sleep 0.5
hilbench run /work/socketcan-two-wheels.yaml --dbc /work/agv.dbc --out /tmp/bench --max-lateness-ms 20 -q > /tmp/bench.txt 2>&1
bench_rc=$?
kill -TERM $fw2 $fw3; wait $fw2; fw2_rc=$?; wait $fw3; fw3_rc=$?
sleep 0.5
kill -INT $live; kill -TERM $dump $iodump
wait $live; live_rc=$?
wait $dump $iodump 2>/dev/null

echo "--- hilbench (exit $bench_rc)"; cat /tmp/bench.txt
grep -oE '(PASS|FAIL|INCONCLUSIVE) [a-z_0-9]+: .*' /tmp/bench/junit.xml | sort -u > /tmp/verdicts.txt
sed "s/^/  verdict /" /tmp/verdicts.txt  # indented: a FAIL line of the guest's own is a failure
echo "--- wheel_node 2 (exit $fw2_rc)"; cat /tmp/fw2.txt
echo "--- wheel_node 3 (exit $fw3_rc)"; cat /tmp/fw3.txt
echo "--- cananalyze --interface can1 (exit $live_rc)"; cat /tmp/live.txt

# Every verdict holds but, with the bench behind real time, the timing ones (bench_verdicts.sh).
judge_bench_verdicts "$bench_rc"
# Both real nodes ran to the end on can0, each with frames of its own, and no frame from
# can0 went unattributed (only the two firmwares send there).
for n in 2 3; do
  other=$((5 - n))
  line=$(grep "^PASS external_node_${n}_running: " /tmp/verdicts.txt)
  echo "$line" | grep -q "on can0 to the end beside node $other: [1-9][0-9]* frames from the node" \
    && echo "ok   node $n on can0 beside node $other ran to the end with frames of its own" \
    || { echo "FAIL node $n on can0: '$line'"; fail=1; }
  echo "$line" | grep -q " 0 frames from can0 matched no real node" && echo "ok   node $n: no unmatched frame on can0" \
    || { echo "FAIL node $n: unmatched frames: '$line'"; fail=1; }
done
# Both real nodes' heartbeats reached the bench through can0 (judged for their gaps only
# while the bench kept real time).
for n in 2 3; do
  hb=$(grep -c " agv 10$n#" /tmp/bench/scenarios/drive/trace.log)
  [ "$hb" -gt 20 ] && echo "ok   node $n: $hb HEARTBEAT_N$n on the virtual bus" || { echo "FAIL node $n: $hb heartbeats"; fail=1; }
done
if ! bench_behind_real_time; then
  grep -q '^PASS heartbeats_present' /tmp/verdicts.txt && echo "ok   heartbeats of every node, nodes 2 and 3 through can0" \
    || { echo "FAIL heartbeats"; fail=1; }
fi
for m in WHEEL2_STATUS WHEEL3_STATUS; do
  grep -q "^[A-Z]* cycle_time: .*$m: mean period" /tmp/verdicts.txt && echo "ok   $m period judged" \
    || { echo "FAIL $m period"; fail=1; }
done
# Both wheels turn in the plant: each firmware's motor voltages reached the bench, the
# encoder samples went out, and each status on can1 reports a non-zero pulse rate.
for n in 2 3; do
  enc=$(grep -c " vcan0 50$n#" /tmp/io.log); mot=$(grep -c " vcan0 51$n#" /tmp/io.log)
  [ "$enc" -gt 100 ] && [ "$mot" -gt 100 ] && echo "ok   plant I/O of node $n on vcan0: $enc HIL_ENCODER_$n, $mot HIL_MOTOR_$n" \
    || { echo "FAIL plant I/O of node $n on vcan0: $enc HIL_ENCODER_$n, $mot HIL_MOTOR_$n"; fail=1; }
  turning=$(grep " can1 06$n#" /tmp/peer.log | grep -vc " can1 06$n#00000")
  [ "$turning" -gt 10 ] && echo "ok   wheel $n turned: $turning WHEEL${n}_STATUS with a non-zero pulse rate" \
    || { echo "FAIL wheel $n never turned"; fail=1; }
done
# The emulated nodes were heard on the real bus.
for id in 020 061 101; do
  n=$(grep -c " can1 $id#" /tmp/peer.log)
  [ "$n" -gt 5 ] && echo "ok   emulated traffic on can1: $n frames of $id" || { echo "FAIL no $id on can1"; fail=1; }
done
# No frame of one real node came back onto can1 from the bench (node 3's frame reaches node
# 2's controller on the virtual bus): each status is on can1 about as often as it is on the
# virtual bus ("agv" in trace.log), not twice as often.
# With the bench behind real time the firmwares ran longer than the scenario's simulated
# time and sent more than the bench read (measured 3006 on can1 against 1656 with the bench
# 60 s behind): then the ratio says nothing and only rx <= on1 is judged.
for n in 2 3; do
  rx=$(grep -c " agv 06$n#" /tmp/bench/scenarios/drive/trace.log)
  on1=$(grep -c " can1 06$n#" /tmp/peer.log)
  if bench_behind_real_time; then
    [ "$rx" -gt 0 ] && [ "$rx" -le "$on1" ] \
      && echo "ok   WHEEL${n}_STATUS: $on1 on can1, $rx on the virtual bus (echo not judged: the bench was behind real time)" \
      || { echo "FAIL WHEEL${n}_STATUS: $on1 on can1, $rx on the virtual bus"; fail=1; }
  else
    [ "$rx" -gt 0 ] && [ "$rx" -le "$on1" ] && [ $((2 * on1)) -lt $((3 * rx)) ] \
      && echo "ok   WHEEL${n}_STATUS: $on1 on can1, $rx on the virtual bus, none echoed" \
      || { echo "FAIL WHEEL${n}_STATUS: $on1 on can1, $rx on the virtual bus"; fail=1; }
  fi
done

# The analyzer's live capture on can1 against candump's log of the same traffic: exact, where it is whole.
check "cananalyze live exit" "$live_rc" 0
cananalyze /tmp/peer.log --out /tmp/file -q; check "cananalyze of candump's log exit" "$?" 0
field() { sed -n "s/^    \"$2\": \([0-9]*\),*$/\1/p" "$1/report.json" | head -n1; }
if live_capture_whole /tmp/live /tmp/file; then
  for f in frames bits_exact bits_worst_case bits_no_stuffing remote_frames extended_frames error_frames; do
    check "live = candump: $f" "$(field /tmp/live $f)" "$(field /tmp/file $f)"
  done
fi
[ "$(field /tmp/live frames)" -ge 500 ] && echo "ok   traffic: $(field /tmp/live frames) frames" || { echo "FAIL too little traffic"; fail=1; }
exit $fail
