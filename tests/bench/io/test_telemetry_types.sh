#!/usr/bin/env bash
# The telemetry types outside C++: every message of a run's LCM logs decodes with the
# Python types (lcm-gen -p), and with the Java types of agvlcm.jar as lcm-spy finds them,
# when the jar was built; a message of a foreign type fails both checks. The joined log
# of the campaign plays scenarios back to back (no stretch of log time without messages
# longer than the gap between scenarios).
# Usage: test_telemetry_types.sh HILBENCH PYTHON_TYPES_DIR FIXTURES [JAVA JAVAC AGVLCM_JAR LCM_JAR]
set -euo pipefail
hilbench=$1 pytypes=$2 fixtures=$3
java=${4:-} javac=${5:-} agvjar=${6:-} lcmjar=${7:-}
here="$(cd "$(dirname "$0")" && pwd)"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
types=(agv_pose_t agv_wheels_t agv_imu_t agv_laser_scan_t agv_bus_stats_t agv_verdict_t)

"$hilbench" run "$fixtures/campaigns/smoke.yaml" --out "$tmp/out" -j 2 -q >/dev/null
for log in "$tmp/out/scenarios/drive/telemetry.lcmlog" "$tmp/out/telemetry.lcmlog"; do
  python3 "$here/check_telemetry_log.py" "$pytypes" "$log" "${types[@]}"
done

# A log of one message whose type is none of ours: the checks must fail, naming it.
python3 - "$tmp/foreign.lcmlog" <<'PY'
import struct, sys
channel, data = b"OTHER", bytes.fromhex("0123456789abcdef") + b"\0" * 8
with open(sys.argv[1], "wb") as f:
    f.write(struct.pack(">IqqII", 0xEDA1DA01, 0, 1000, len(channel), len(data)) + channel + data)
PY
expect="$tmp/foreign.lcmlog: event 0 on OTHER: error: no agvlcm type has fingerprint 0x0123456789abcdef"
if got=$(python3 "$here/check_telemetry_log.py" "$pytypes" "$tmp/foreign.lcmlog" 2>&1); then
  echo "FAIL: a foreign type decoded with the Python types"; exit 1
fi
[ "$got" = "$expect" ] || { echo "FAIL: expected '$expect', got '$got'"; exit 1; }

# Back to back: log times never go backwards and never leave a gap over 1.5 s.
python3 - "$tmp/out/telemetry.lcmlog" <<'PY'
import struct, sys
data = open(sys.argv[1], "rb").read()
at, last, worst, channels = 0, None, 0, set()
while at < len(data):
    _, _, t, cl, dl = struct.unpack_from(">IqqII", data, at)
    channels.add(data[at + 28:at + 28 + cl].decode())
    at += 28 + cl + dl
    if last is not None:
        if t < last:
            raise SystemExit(f"FAIL: joined log time goes back from {last} to {t} us")
        worst = max(worst, t - last)
    last = t
if worst > 1_500_000:
    raise SystemExit(f"FAIL: joined log has {worst / 1e6:.1f} s without a message")
if "AGV_POSE/drive" not in channels or "AGV_POSE/supervisor-crash" not in channels:
    raise SystemExit(f"FAIL: joined log channels {sorted(channels)}")
print(f"joined log: back to back, longest gap {worst / 1e6:.3f} s")
PY

if [ -z "$agvjar" ]; then
  echo "lcm-spy types: agvlcm.jar not built (no JDK or no lcm.jar): Java check skipped"
  exit 0
fi
"$javac" -nowarn -cp "$lcmjar" -d "$tmp/classes" "$here/CheckSpyTypes.java"
cp="$agvjar:$lcmjar:$tmp/classes"
# lcm-spy's class path holds jchart2d too (Debian: libjchart2d-java); its type scan then
# loads every class of lcm.jar without complaint.
[ -f /usr/share/java/jchart2d.jar ] && cp="$cp:/usr/share/java/jchart2d.jar"
"$java" -cp "$cp" CheckSpyTypes "$tmp/out/scenarios/drive/telemetry.lcmlog" "${types[@]}"
"$java" -cp "$cp" CheckSpyTypes "$tmp/out/telemetry.lcmlog" "${types[@]}"
expect="$tmp/foreign.lcmlog: event 0 on OTHER: error: no type on the class path has fingerprint 0x0123456789abcdef"
# lcm-spy's type database reports on stdout what it scanned; the verdict is the last line.
if got=$("$java" -cp "$cp" CheckSpyTypes "$tmp/foreign.lcmlog" 2>&1); then
  echo "FAIL: a foreign type decoded with the Java types"; exit 1
fi
got=$(printf '%s\n' "$got" | tail -n 1)
[ "$got" = "$expect" ] || { echo "FAIL: expected '$expect', got '$got'"; exit 1; }
echo "telemetry types: Python and Java (lcm-spy) decode every message"
