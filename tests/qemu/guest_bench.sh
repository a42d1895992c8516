# Guest side of the bench-over-SocketCAN test. can0 and can1 are two SJA1000s on one
# emulated bus. The bench runs fixtures/campaigns/socketcan-wheel.yaml with node 2 on
# can0 (its plant I/O on vcan0); the sample wheel firmware plays node 2 on can1. On can1,
# where the firmware's and the bench's traffic meet, three captures of the same traffic
# run side by side: cananalyze --interface (live), can-utils' candump (logged, then read by
# cananalyze) and canbusload -e. Prints "ok"/"FAIL" lines; the host fails on any FAIL.
set -u
IP=/usr/sbin/ip
fail=0
check() { if [ "$2" = "$3" ]; then echo "ok   $1: $2"; else echo "FAIL $1: '$2' against '$3'"; fail=1; fi; }
. /work/bench_verdicts.sh
for i in can0 can1; do $IP link set $i type can bitrate 125000 && $IP link set $i up || { echo "FAIL $i up"; exit 1; }; done
$IP link add dev vcan0 type vcan && $IP link set vcan0 up || { echo "FAIL vcan0"; exit 1; }

cananalyze --interface can1 --out /tmp/live -q > /tmp/live.txt 2>&1 & live=$!
candump -L "can1,0:0,#FFFFFFFF" > /tmp/peer.log 2> /tmp/peer.err & dump=$!
canbusload -e can1@125000 > /tmp/busload.txt & load=$!
candump -L vcan0 > /tmp/io.log 2> /tmp/io.err & iodump=$!
sleep 1
wheel_node --node 2 --bus socketcan:can1 --io socketcan:vcan0 > /tmp/fw.txt 2>&1 & fw=$!
sleep 0.5
hilbench run /work/socketcan-wheel.yaml --dbc /work/agv.dbc --out /tmp/bench --max-lateness-ms 20 -q > /tmp/bench.txt 2>&1
bench_rc=$?
kill -TERM $fw; wait $fw; fw_rc=$?
sleep 1.2  # canbusload sums in one-second lines: let its last one be printed
kill -INT $live; kill -TERM $dump $load $iodump
wait $live; live_rc=$?
wait $dump $load $iodump 2>/dev/null

echo "--- hilbench (exit $bench_rc)"; cat /tmp/bench.txt
# Each verdict once, from junit.xml's system-out ("PASS name: measured ... - evidence").
grep -oE '(PASS|FAIL|INCONCLUSIVE) [a-z_0-9]+: .*' /tmp/bench/junit.xml | sort -u > /tmp/verdicts.txt
sed "s/^/  verdict /" /tmp/verdicts.txt  # indented: a FAIL line of the guest's own is a failure
echo "--- wheel_node (exit $fw_rc)"; cat /tmp/fw.txt
echo "--- cananalyze --interface can1 (exit $live_rc)"; cat /tmp/live.txt

# The bench ran with the firmware as node 2: the node ran to the end, its heartbeat and
# status reached the bench through can1 -> can0, its status period was judged. No verdict
# fails but, with the bench behind real time, the timing ones (bench_verdicts.sh).
judge_bench_verdicts "$bench_rc"
grep -q '^PASS external_node_2_running: .* on can0 to the end' /tmp/verdicts.txt && echo "ok   node 2 on can0 ran to the end" \
  || { echo "FAIL node 2 on can0"; fail=1; }
if ! bench_behind_real_time; then
  grep -q '^PASS heartbeats_present' /tmp/verdicts.txt && echo "ok   heartbeats of every node, node 2's through can0" \
    || { echo "FAIL heartbeats"; fail=1; }
fi
grep -q '^[A-Z]* cycle_time: .*WHEEL2_STATUS: mean period' /tmp/verdicts.txt && echo "ok   WHEEL2_STATUS period judged" \
  || { echo "FAIL WHEEL2_STATUS period"; fail=1; }
# The plant I/O: the bench's encoder samples out, the firmware's motor voltages back, and
# a wheel that turned (WHEEL2_STATUS with a non-zero EncoderPulseRate on the bus).
enc=$(grep -c ' vcan0 502#' /tmp/io.log); mot=$(grep -c ' vcan0 512#' /tmp/io.log)
[ "$enc" -gt 100 ] && [ "$mot" -gt 100 ] && echo "ok   plant I/O on vcan0: $enc HIL_ENCODER_2, $mot HIL_MOTOR_2" \
  || { echo "FAIL plant I/O on vcan0: $enc HIL_ENCODER_2, $mot HIL_MOTOR_2"; fail=1; }
turning=$(grep ' can1 062#' /tmp/peer.log | grep -vc ' can1 062#00000' )
[ "$turning" -gt 10 ] && echo "ok   wheel 2 turned: $turning WHEEL2_STATUS with a non-zero pulse rate" \
  || { echo "FAIL wheel 2 never turned"; fail=1; }
# Emulated nodes were heard on the real bus: the supervisor's TASK and node 1's status.
for id in 020 061 101; do
  n=$(grep -c " can1 $id#" /tmp/peer.log)
  [ "$n" -gt 5 ] && echo "ok   emulated traffic on can1: $n frames of $id" || { echo "FAIL no $id on can1"; fail=1; }
done

# The analyzer's live capture against candump's log of the same traffic: exact, where it is whole.
check "cananalyze live exit" "$live_rc" 0
cananalyze /tmp/peer.log --out /tmp/file -q; check "cananalyze of candump's log exit" "$?" 0
field() { sed -n "s/^    \"$2\": \([0-9]*\),*$/\1/p" "$1/report.json" | head -n1; }
if live_capture_whole /tmp/live /tmp/file; then
  for f in frames bits_exact bits_exact_canbusload bits_worst_case bits_no_stuffing remote_frames extended_frames error_frames; do
    check "live = candump: $f" "$(field /tmp/live $f)" "$(field /tmp/file $f)"
  done
  # Error frames by class (linux/can/error.h) as both captures saw them.
  classes() { sed -n '/"by_class"/,/}/p' "$1/report.json" | tr -d ' ,"' | grep -v -e by_class -e '}' | grep -v ':0$' | tr '\n' ' '; }
  check "live = candump: error classes (non-zero)" "$(classes /tmp/live)" "$(classes /tmp/file)"
  # canbusload -e on the same interface: frames and bits, to the bit.
  cbl_frames=$(awk '/can1@/ {f += $2} END {print f + 0}' /tmp/busload.txt)
  cbl_bits=$(awk '/can1@/ {b += $3} END {print b + 0}' /tmp/busload.txt)
  check "live = canbusload -e: frames" "$(field /tmp/live frames)" "$cbl_frames"
  check "live = canbusload -e: bits" "$(field /tmp/live bits_exact_canbusload)" "$cbl_bits"
fi
grep ' can1 2[0-9A-F]\{7\}#' /tmp/peer.log | head -n 4 | sed 's/^/  error frame on can1: /'
[ "$(field /tmp/live frames)" -ge 500 ] && echo "ok   traffic: $(field /tmp/live frames) frames" || { echo "FAIL too little traffic"; fail=1; }

# Error state through netlink: what the bench reported of can0 against iproute2.
link=$($IP -details -statistics link show can0)
state=$(echo "$link" | sed -n 's/.*can state \([A-Z-]*\) .*/\1/p' | head -n1 | tr 'A-Z' 'a-z')
berr=$(echo "$link" | sed -n 's/.*(berr-counter tx \([0-9]*\) rx \([0-9]*\)).*/tec \1 rec \2/p' | head -n1)
reported=$(grep -o 'link can0: [^"]*' /tmp/bench/summary.json | head -n1)
echo "bench: $reported"
echo "$reported" | grep -q "link can0: $state, $berr, bitrate 125000 bit/s" && echo "ok   netlink: can0 $state, $berr, as ip -details says" \
  || { echo "FAIL netlink: ip says '$state, $berr'"; fail=1; }
exit $fail
