#!/usr/bin/env bash
# End-to-end tests of cananalyze: exit codes, the three reports parsed back and validated
# (junit.xml against tests/analyzer/junit.xsd with xmllint, report.json against
# docs/analyzer-report.schema.json when a Python with jsonschema is given), bad input
# giving a located error and no report, the rta subcommand, --help and misuse.
#   cli_test.sh CANANALYZE SOURCE_DIR [PYTHON]
set -uo pipefail
tool=$1
src=$2
python=${3:-}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
failures=0
fail() { echo "FAIL: $*" >&2; failures=$((failures + 1)); }
expect_exit() {  # expected, description, command...
  local want=$1 what=$2; shift 2
  "$@" >"$work/out" 2>"$work/err"
  local got=$?
  [ "$got" -eq "$want" ] || { fail "$what: exit $got, expected $want"; cat "$work/out" "$work/err" >&2; }
}
trace=$src/fixtures/traces/agv-short.log
dbc=$src/fixtures/agv.dbc

# A passing run: exit 0, three files, both schemas.
expect_exit 0 "passing requirements" "$tool" "$trace" --dbc "$dbc" \
  --requirements "$src/fixtures/requirements/agv-short.yaml" --out "$work/pass"
for f in report.json junit.xml report.html; do [ -s "$work/pass/$f" ] || fail "pass: $f missing"; done
grep -q "^verdict: PASS" "$work/out" || fail "pass: no PASS verdict in the summary"
# The requirements' plot_signals are plotted over time, decoded from the trace.
grep -q 'id="plot-signals-0"' "$work/pass/report.html" || fail "pass: no signal plot in report.html"
grep -q 'HEARTBEAT_N2.HeartbeatCounter' "$work/pass/report.html" || fail "pass: the chosen signal is not plotted"
xmllint --noout --schema "$src/tests/analyzer/junit.xsd" "$work/pass/junit.xml" 2>"$work/xml" ||
  { fail "junit.xml does not validate"; cat "$work/xml" >&2; }
python3 - "$work/pass/report.json" "$trace" <<'PY' || fail "report.json content"
import json, sys
r = json.load(open(sys.argv[1]))
# Count the log's frame lines independently: error frames carry CAN_ERR_FLAG in the id.
frames = errors = 0
for line in open(sys.argv[2]):
    if not line.startswith("("):
        continue
    ident = line.split()[2].split("#")[0]
    if len(ident) == 8 and int(ident, 16) & 0x20000000:
        errors += 1
    else:
        frames += 1
b = r["bus"]
assert b["frames"] == frames, (b["frames"], frames)
assert b["error_frames"] == errors == 3
assert 0 < b["load_mean"] < 1
ids = {i["id"]: i for i in r["ids"]}
assert ids[0x101]["count"] == 6
assert ids[0x101]["rta_bound_ns"] is not None   # in the DBC
assert ids[0x111]["rta_bound_ns"] is None        # not in the DBC
assert r["verdict"] == "pass" and all(c["passed"] for c in r["checks"])
PY
if [ -n "$python" ] && "$python" -c "import jsonschema" 2>/dev/null; then
  "$python" - "$src/docs/analyzer-report.schema.json" "$work/pass/report.json" <<'PY' || fail "report.json does not match its schema"
import json, sys, jsonschema
schema = json.load(open(sys.argv[1]))
jsonschema.Draft202012Validator.check_schema(schema)
jsonschema.validate(json.load(open(sys.argv[2])), schema)
PY
fi

# CAN FD frames are read and measured: fd-mixed.log holds 123##1DEADBEEF among classical
# frames. ISO length of that frame (base, BRS, DLC 4, DE AD BE EF) is 22 + 32 + 27 + 13
# bits plus its dynamic stuff bits; the data phase runs at --data-bitrate.
expect_exit 0 "CAN FD trace" "$tool" "$src/fixtures/traces/fd-mixed.log" --bitrate 500000 --data-bitrate 2000000 \
  --out "$work/fd" --quiet
python3 - "$work/fd/report.json" <<'PY' || fail "CAN FD report.json content"
import json, sys
r = json.load(open(sys.argv[1]))
b = r["bus"]
assert r["config"]["data_bitrate"] == 2000000 and r["config"]["fd_format"] == "iso"
assert b["frames"] == 4 and b["fd_frames"] == 1 and b["brs_frames"] == 1, b
assert b["bits_nominal"] + b["bits_data"] == b["bits_exact"]
assert b["bits_data"] > 0
ids = {i["id"]: i for i in r["ids"]}
assert ids[0x123]["fd"] and ids[0x123]["brs"]
assert not ids[0x101]["fd"]
PY
grep -q "FD BRS" "$work/fd/report.html" || fail "CAN FD: no format column in the HTML"
if [ -n "$python" ] && "$python" -c "import jsonschema" 2>/dev/null; then
  "$python" - "$src/docs/analyzer-report.schema.json" "$work/fd/report.json" <<'PY' || fail "CAN FD report.json does not match its schema"
import json, sys, jsonschema
jsonschema.validate(json.load(open(sys.argv[2])), json.load(open(sys.argv[1])))
PY
fi
expect_exit 1 "--data-bitrate out of range" "$tool" "$trace" --data-bitrate 10 --out "$work/fdbad"

# Two CAN FD buses with their own data bitrates: each bus's FD frames and its RTA take its
# own. FAST (64 bytes, BRS) at 500 kbit/s: 34 nominal + 678 data bits worst case
# (docs/rta.md, CAN FD messages); R = C_SLOW + C_FAST = 270,000 + 407,000 ns with a 2 Mbit/s
# data phase (can0), 270,000 + 237,500 ns with 4 Mbit/s (can1).
expect_exit 0 "CAN FD, a data bitrate per bus" "$tool" "$src/fixtures/traces/fd-two-buses.log" \
  --dbc "$src/fixtures/dbc/fd-rta.dbc" --bitrate 500000 --data-bitrate can0=2000000 --data-bitrate can1=4000000 \
  --out "$work/fd2" --quiet
python3 - "$work/fd2/report.json" <<'PY' || fail "CAN FD per-bus data bitrate: report.json content"
import json, sys
r = json.load(open(sys.argv[1]))
buses = {b["name"]: b for b in r["buses"]}
assert set(buses) == {"can0", "can1"}, buses.keys()
want = {"can0": (2000000, 407000, 677000), "can1": (4000000, 237500, 507500)}
for name, (rate, c, resp) in want.items():
    b = buses[name]
    assert b["config"]["data_bitrate"] == rate, (name, b["config"])
    assert b["bus"]["fd_frames"] == 20 and b["bus"]["brs_frames"] == 20, b["bus"]
    m = {x["id"]: x for x in b["rta"]["messages"]}
    assert m[0x100]["transmission_ns"] == c, (name, m[0x100])
    assert m[0x100]["response_ns"] == resp and m[0x200]["response_ns"] == resp, (name, m[0x100], m[0x200])
    ids = {i["id"]: i for i in b["ids"]}
    assert ids[0x100]["rta_bound_ns"] == resp and ids[0x100]["fd"], ids[0x100]
assert buses["can1"]["bus"]["bits_data"] == buses["can0"]["bus"]["bits_data"]
assert buses["can1"]["bus"]["load_mean"] < buses["can0"]["bus"]["load_mean"]
PY
expect_exit 1 "--data-bitrate of a bus the traces lack" "$tool" "$src/fixtures/traces/fd-two-buses.log" \
  --data-bitrate can7=2000000 --out "$work/fd3"

# A failing run: exit 2, the failures in JUnit.
expect_exit 2 "failing requirements" "$tool" "$trace" --requirements "$src/fixtures/requirements/agv-short-fail.yaml" \
  --out "$work/fail" --quiet
xmllint --noout --schema "$src/tests/analyzer/junit.xsd" "$work/fail/junit.xml" 2>/dev/null || fail "failing junit.xml does not validate"
[ "$(grep -c '<failure ' "$work/fail/junit.xml")" -eq 4 ] || fail "expected 4 failures in junit.xml"
grep -q 'name="id.0x555.present"' "$work/fail/junit.xml" || fail "absent identifier not reported"

# Bad input: a located error, exit 1, no report (not even a partial one).
expect_exit 1 "bad hex" "$tool" "$src/fixtures/traces/bad/bad-hex.log" --out "$work/bad"
grep -q "bad-hex.log:4:" "$work/err" || { fail "bad hex: no file:line in the error"; cat "$work/err" >&2; }
[ ! -e "$work/bad/report.json" ] && [ ! -e "$work/bad/junit.xml" ] || fail "bad input left a report"
for f in "$src"/fixtures/traces/bad/*.log; do
  expect_exit 1 "$(basename "$f")" "$tool" "$f" --out "$work/bad"
  grep -q "$(basename "$f"):[0-9]" "$work/err" || fail "$(basename "$f"): no line number in the error"
done
[ -z "$(ls -A "$work/bad" 2>/dev/null)" ] || fail "bad inputs left files behind"
expect_exit 1 "bad requirements" "$tool" "$trace" --requirements "$src/fixtures/requirements/bad_unknown_key.yaml" --out "$work/badreq"
grep -q "bad_unknown_key.yaml:3:3: error: unknown key 'laod_peak_max'" "$work/err" || fail "requirements error not located"
[ ! -e "$work/badreq/report.json" ] || fail "bad requirements left a report"
expect_exit 1 "missing trace" "$tool" "$work/none.log" --out "$work/none"
printf 'not a trace\n' >"$work/junk.txt"
expect_exit 1 "unknown format" "$tool" "$work/junk.txt" --out "$work/junk"
[ ! -e "$work/junk/report.json" ] || fail "unknown format left a report"

# Other formats, recognised by content: the same frames in pcap and pcapng give the same
# figures; the ASC and candump versions of agv-short agree on frames and bits.
for f in mixed-kinds.pcap mixed-kinds.pcapng mixed-kinds.nsec.pcap agv-short.asc; do
  expect_exit 0 "$f" "$tool" "$src/fixtures/traces/$f" --out "$work/$f" --quiet
done
python3 - "$work" <<'PY' || fail "formats disagree"
import json, sys
d = sys.argv[1]
# Classic pcap names no interface (one bus); the pcapng's two interfaces are two buses.
full = {n: json.load(open(f"{d}/{n}/report.json")) for n in
        ("mixed-kinds.pcap", "mixed-kinds.pcapng", "mixed-kinds.nsec.pcap", "agv-short.asc", "pass")}
r = {n: j["bus"] for n, j in full.items()}
assert [b["name"] for b in full["mixed-kinds.pcapng"]["buses"]] == ["can0", "can1"]
r["mixed-kinds.pcapng"] = {k: sum(b["bus"][k] for b in full["mixed-kinds.pcapng"]["buses"])
                           for k in ("frames", "error_frames", "bits_exact")}
for k in ("frames", "error_frames", "bits_exact"):
    assert r["mixed-kinds.pcap"][k] == r["mixed-kinds.pcapng"][k] == r["mixed-kinds.nsec.pcap"][k], k
    assert r["agv-short.asc"][k] == r["pass"][k], (k, r["agv-short.asc"][k], r["pass"][k])
assert r["mixed-kinds.pcap"]["frames"] > 0
PY

expect_exit 1 "no such interface" "$tool" --interface nosuchcan0 --duration 0.2 --out "$work/live"
grep -q "nosuchcan0" "$work/err" || fail "interface error does not name the interface"
[ ! -e "$work/live/report.json" ] || fail "failed capture left a report"

# Timestamps going backwards: stated recovery (counted, kept out of the periods).
printf '(1.000000) can0 100#00\n(2.000000) can0 100#00\n(1.500000) can0 100#00\n(3.000000) can0 100#00\n' >"$work/back.log"
expect_exit 0 "backwards timestamps" "$tool" "$work/back.log" --out "$work/back" --quiet
python3 - "$work/back/report.json" <<'PY' || fail "backwards timestamps not counted"
import json, sys
r = json.load(open(sys.argv[1]))
assert r["bus"]["out_of_order"] == 1
i = r["ids"][0]
assert i["count"] == 4 and i["out_of_order"] == 1
assert i["period_min_ns"] == 1_000_000_000 and i["period_max_ns"] == 1_000_000_000
PY

# rta subcommand, help, misuse.
expect_exit 0 "rta" "$tool" rta --dbc "$dbc" --bitrate 125000
grep -q "^0x020 *TASK *WHEEL1" "$work/out" || fail "rta: no line for TASK"
grep -q "^0x010 *ESTOP *WHEEL1 .* >=25.000 " "$work/out" || fail "rta: event message with its minimum interval (GenMsgMinInterval) not analysed"
grep -q "^schedulable: yes" "$work/out" || fail "rta: verdict line"
expect_exit 0 "help" "$tool" --help
grep -q -- "--requirements" "$work/out" || fail "help lists no --requirements"
expect_exit 0 "rta help" "$tool" rta --help
expect_exit 1 "unknown option" "$tool" "$trace" --out "$work/x" --frobnicate
expect_exit 1 "no --out" "$tool" "$trace"
expect_exit 1 "no trace" "$tool" --out "$work/x"
expect_exit 1 "bad mode" "$tool" "$trace" --out "$work/x" --mode fast

# Several buses in one file: can0 and can10 (the same traffic 60 us apart) are two buses,
# each measured as if alone; merged into one they read as 0x101 every 0.06 ms and a load
# above 100 %.
two=$src/fixtures/traces/agv-can0-can10.log
expect_exit 0 "alone" "$tool" "$trace" --out "$work/alone"
expect_exit 0 "two buses" "$tool" "$two" --bitrate can10=500000 --bitrate 125000 --out "$work/two"
grep -q "^== can0 ==" "$work/out" && grep -q "^== can10 ==" "$work/out" || fail "two buses: no section per bus in the summary"
xmllint --noout --schema "$src/tests/analyzer/junit.xsd" "$work/two/junit.xml" 2>/dev/null || fail "two buses: junit.xml does not validate"
[ "$(grep -c '<testsuite ' "$work/two/junit.xml")" -eq 2 ] || fail "two buses: not one JUnit suite per bus"
grep -q 'id="bus-can10"' "$work/two/report.html" || fail "two buses: no HTML section for can10"
if [ -n "$python" ]; then
  "$python" - "$work/alone/report.json" "$work/two/report.json" <<'PY' || fail "two buses: per-bus figures differ from the bus alone"
import json, sys
alone, two = (json.load(open(p)) for p in sys.argv[1:3])
names = [b["name"] for b in two["buses"]]
assert names == ["can0", "can10"], names
can0, can10 = two["buses"]
assert can0["config"]["bitrate"] == 125000 and can10["config"]["bitrate"] == 500000
assert can0["bus"]["load_mean_exact"] == alone["bus"]["load_mean_exact"], (can0["bus"]["load_mean_exact"], alone["bus"]["load_mean_exact"])
assert can0["bus"]["load_mean_exact"] < 1.0 and can10["bus"]["load_mean_exact"] < can0["bus"]["load_mean_exact"]
assert can0["ids"] == alone["ids"], "can0's per-id figures are not those of the bus alone"
assert [i["count"] for i in can10["ids"]] == [i["count"] for i in alone["ids"]]
PY
  if "$python" -c "import jsonschema" 2>/dev/null; then
    "$python" - "$src/docs/analyzer-report.schema.json" "$work/two/report.json" <<'PY' || fail "two buses: report.json does not match its schema"
import json, sys, jsonschema
jsonschema.validate(json.load(open(sys.argv[2])), json.load(open(sys.argv[1])))
PY
  fi
fi
expect_exit 0 "--bus can10" "$tool" "$two" --bus can10 --out "$work/one"
grep -q "^== can" "$work/out" && fail "--bus can10: more than one bus reported"
expect_exit 1 "--bus of no bus" "$tool" "$two" --bus can3 --out "$work/nobus"
grep -q "no such bus (buses: can0, can10)" "$work/err" || fail "--bus can3: message"
[ -e "$work/nobus/report.json" ] && fail "--bus can3: a report was written"
expect_exit 1 "--bitrate malformed" "$tool" "$two" --bitrate can10=fast --out "$work/badrate"
grep -q "got 'can10=fast'" "$work/err" || fail "--bitrate can10=fast: message"
# Requirements that name a bus: checked on that bus only (a load limit can0 meets and
# can10 at 125 kbit/s does too; the failing one only on can10).
printf 'interface: can10\nbus:\n  load_mean_max: 0.01\n' > "$work/can10-fail.yaml"
printf 'interface: can0\nbus:\n  load_mean_max: 0.99\n' > "$work/can0-pass.yaml"
expect_exit 2 "requirements naming can10 fail there" "$tool" "$two" --requirements "$work/can10-fail.yaml" \
  --requirements "$work/can0-pass.yaml" --out "$work/req"
if [ -n "$python" ]; then
  "$python" - "$work/req/report.json" <<'PY' || fail "requirements by bus: checks"
import json, sys
r = json.load(open(sys.argv[1]))
can0, can10 = r["buses"]
assert [c["passed"] for c in can0["checks"]] == [True], can0["checks"]
assert [c["passed"] for c in can10["checks"]] == [False], can10["checks"]
assert r["verdict"] == "fail" and {c["name"].split(":")[0] for c in r["checks"]} == {"can0", "can10"}
PY
fi
expect_exit 0 "requirements naming can0 pass" "$tool" "$two" --requirements "$work/can0-pass.yaml" --out "$work/req0"
expect_exit 1 "requirements naming no bus" "$tool" "$trace" --requirements "$work/can10-fail.yaml" --out "$work/req1"
grep -q "interface can10: the traces have no such bus" "$work/err" || fail "requirements of a missing bus: message"

# --allow-empty: an input without a CAN frame is an error (exit 1, the reason, no report)
# unless --allow-empty, which analyses it (exit 0 with the reports; limits that cannot be
# measured on it fail, exit 2).
python3 -c "import struct; open('$work/empty.pcap','wb').write(struct.pack('<IHHiIII',0xa1b2c3d4,2,4,0,0,65535,227))"
expect_exit 1 "an input without frames" "$tool" "$work/empty.pcap" --out "$work/empty1"
grep -q "empty.pcap: error: no frames read" "$work/err" || fail "no frames: message"
[ ! -e "$work/empty1/report.json" ] || fail "no frames: a report was written"
expect_exit 0 "--allow-empty analyses an input without frames" "$tool" "$work/empty.pcap" --allow-empty --out "$work/empty2"
[ -s "$work/empty2/report.json" ] || fail "--allow-empty: no report.json"
printf 'bus:\n  load_mean_max: 0.5\n' > "$work/load.yaml"
expect_exit 2 "--allow-empty: a limit that cannot be measured fails" "$tool" "$work/empty.pcap" --allow-empty \
  --requirements "$work/load.yaml" --out "$work/empty3"

# Requirements that ask for nothing are errors, not a pass with 0 checks.
printf '# nothing\n' > "$work/nothing.yaml"
expect_exit 1 "an empty requirements file" "$tool" "$trace" --requirements "$work/nothing.yaml" --out "$work/nothing"
grep -q "nothing.yaml:1:1: error: the file holds no requirement" "$work/err" || fail "empty requirements: message"
printf 'all_ids:\n  jitter_std_max_us: 100\n' > "$work/generic.yaml"
expect_exit 1 "all_ids limits that select nothing" "$tool" "$work/empty.pcap" --allow-empty \
  --requirements "$work/generic.yaml" --out "$work/generic"
grep -q "generic.yaml: error: its limits select no check" "$work/err" || fail "selects nothing: message"
expect_exit 2 "all_ids limits that select checks" "$tool" "$trace" --requirements "$work/generic.yaml" --out "$work/generic2"

# Message names resolve against the DBC when the file is read.
for i in 0 1 2 3 4; do printf '(%d.%03d000) can0 041#0000000000000000\n' 0 $((i * 25)); done > "$work/wheel1.log"
printf 'ids:\n  - id: WHEEL1_CMD\n    gap_max_ms: 100\n' > "$work/named.yaml"
expect_exit 0 "a message named in the requirements" "$tool" "$work/wheel1.log" --dbc "$dbc" \
  --requirements "$work/named.yaml" --out "$work/named"
grep -q "id.0x041.gap_max" "$work/named/report.json" || fail "named message: its check is not 0x041's"
printf 'ids:\n  - id: WHEEL1_CDM\n    gap_max_ms: 100\n' > "$work/misnamed.yaml"
expect_exit 1 "a misspelt message name" "$tool" "$work/wheel1.log" --dbc "$dbc" \
  --requirements "$work/misnamed.yaml" --out "$work/misnamed"
grep -q "misnamed.yaml:2:9: error: unknown message 'WHEEL1_CDM' (did you mean WHEEL1_CMD?)" "$work/err" ||
  fail "misspelt message: message"
expect_exit 1 "a message name without a DBC" "$tool" "$work/wheel1.log" --requirements "$work/named.yaml" --out "$work/nodbc"

if [ "$failures" -ne 0 ]; then echo "$failures failed" >&2; exit 1; fi
echo "cananalyze CLI: all checks passed"
