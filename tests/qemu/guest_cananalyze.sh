# Guest side of the live-analyzer test: cananalyze reads can1 live while can-utils'
# candump (error mask #FFFFFFFF: error frames too) logs the same traffic; the figures
# cananalyze computes from its live capture and from candump's log must agree exactly
# (frames, exact bits in every mode, remote, extended and error frames).
set -u
IP=/usr/sbin/ip
fail=0
check() { if [ "$2" = "$3" ]; then echo "ok   $1: $2"; else echo "FAIL $1: live '$2', candump '$3'"; fail=1; fi; }
for i in can0 can1; do $IP link set $i type can bitrate 125000 && $IP link set $i up; done
cananalyze --interface can1 --duration 12 --out /tmp/live -q > /tmp/live.txt 2>&1 & live=$!
candump -L "can1,0:0,#FFFFFFFF" > /tmp/peer.log 2> /tmp/peer.err & dump=$!
# No traffic before both capture sockets are open: a sanitizer build starts slowly on an
# emulated CPU (it missed the first 26 frames after a fixed 1 s).
ready() { for f in /proc/$1/fd/*; do case "$(readlink "$f")" in socket:*) return 0 ;; esac; done; return 1; }
for _ in $(seq 1 150); do ready $live && ready $dump && break; sleep 0.2; done
ready $live || echo "FAIL cananalyze opened no socket in 30 s"
sleep 0.5
# 150 frames: standard and extended identifiers, data lengths 0..8, some remote frames.
cangen can0 -g 4 -n 100 -I r -L r -D r
cangen can0 -g 4 -n 30 -e -I r -L r -D r
cangen can0 -g 4 -n 20 -R -I r -L 2
sleep 1
kill $dump; wait $dump 2>/dev/null
wait $live; rc=$?
cat /tmp/live.txt
check "live exit" "$rc" 0
cananalyze /tmp/peer.log --out /tmp/file -q; check "file exit" "$?" 0
field() { sed -n "s/^    \"$2\": \([0-9]*\),*$/\1/p" "$1/report.json" | head -n1; }
for f in frames bits_exact bits_exact_canbusload bits_worst_case bits_no_stuffing remote_frames extended_frames error_frames; do
  check "$f" "$(field /tmp/live $f)" "$(field /tmp/file $f)"
done
# cangen may meet a full transmit queue (ENOBUFS); what reached the bus is what counts.
[ "$(field /tmp/live frames)" -ge 100 ] && echo "ok   traffic: at least 100 frames" || { echo "FAIL too little traffic"; fail=1; }
exit $fail
