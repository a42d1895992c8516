# Guest side of the canbusload cross-check: canbusload in its three modes (-e exact, default
# worst case, -i no stuffing) counts the frames canplayer replays on vcan0; prints
# "<mode> <frames> <bits>" summed over canbusload's one-second lines.
set -u
IP=/usr/sbin/ip
$IP link add dev vcan0 type vcan && $IP link set vcan0 up || { echo "FAIL vcan0"; exit 1; }
canbusload -e vcan0@125000 > /tmp/exact.txt & e=$!
canbusload vcan0@125000 > /tmp/worst.txt & w=$!
canbusload -i vcan0@125000 > /tmp/nostuff.txt & n=$!
# No traffic before the three canbusload sockets are open: on an emulated CPU of a loaded
# host a fixed 1.5 s was not enough (they missed 18, 4 and 9 of the 300 frames).
ready() { for f in /proc/$1/fd/*; do case "$(readlink "$f")" in socket:*) return 0 ;; esac; done; return 1; }
for _ in $(seq 1 150); do ready $e && ready $w && ready $n && break; sleep 0.2; done
ready $e && ready $w && ready $n || echo "FAIL canbusload opened no socket in 30 s"
sleep 1
canplayer -I /work/frames.log -t -g 2 vcan0=can0 || echo "FAIL canplayer"
sleep 2.5
kill -TERM $e $w $n; wait $e $w $n 2>/dev/null
for mode in exact worst nostuff; do
  awk -v m=$mode '/vcan0@/ {f += $2; b += $3} END {print m, f + 0, b + 0}' /tmp/$mode.txt
done
