#!/usr/bin/env python3
"""The bench and the analyzer agree on the same run.

Runs every scenario of fixtures/campaigns/paper.yaml, then analyses each scenario's exact
bench trace (scenarios/NAME/trace.bench) with cananalyze and the requirements file the
bench wrote from that scenario's criteria (scenarios/NAME/requirements.yaml), and checks
that cananalyze gives the bench's pass/fail for every criterion both can judge:

  bus_load_max  <->  bus.load_peak_1000ms
  jitter_max    <->  every id.*.jitter_std_max  (pass only if all pass)
  latency_max   <->  every id.*.latency_max     (pass only if all pass)

with the same measured value (the worst over the messages, as the bench reports it). The
other criteria read the vehicle's ground truth, the fault schedule or the host's timing,
which a bus trace does not hold (docs/bench.md). A second campaign, three of the scenarios with
limits between the runs' figures, must FAIL some criteria and PASS others in both tools the
same way, so agreement cannot come from a check that never fails (or always does).

It also checks that the campaign-level trace.log is read as one bus per scenario (agv1,
agv2, ...), each with the scenario's frame count, and that the shipped requirements
fixtures/requirements/agv.yaml pass on the nominal scenario's trace.bench and trace.log.

  agreement_test.py HILBENCH CANANALYZE SOURCE_DIR
"""
import atexit
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

hilbench, cananalyze, src = sys.argv[1:4]
failures = []

MAPPED = {
    "bus_load_max": re.compile(r"^bus\.load_peak_1000ms$"),
    "jitter_max": re.compile(r"^id\.[^.]+\.jitter_std_max$"),
    "latency_max": re.compile(r"^id\.[^.]+\.latency_max$"),
}
# The bench's unit per criterion -> factor from the analyzer's measured value.
SCALE = {"bus_load_max": 100.0, "jitter_max": 1e-3, "latency_max": 1e-3}


def fail(msg):
    print("FAIL:", msg, file=sys.stderr)
    failures.append(msg)


def run(args, ok=(0,)):
    p = subprocess.run(args, capture_output=True, text=True, timeout=1800)
    if p.returncode not in ok:
        raise SystemExit(f"{' '.join(args)}: exit {p.returncode}\n{p.stdout}\n{p.stderr}")
    return p


def analyse(trace, out, requirements):
    args = [cananalyze, trace, "--dbc", f"{src}/fixtures/agv.dbc", "--out", out, "-q"]
    for r in requirements:
        args += ["--requirements", r]
    run(args, ok=(0, 2))
    return json.load(open(f"{out}/report.json"))


def compare(out_dir, summary, expect_fail_somewhere):
    """Per scenario and mapped criterion: same verdict, same measured value."""
    compared = {"pass": 0, "fail": 0}
    for s in summary["scenarios"]:
        name = s["name"]
        sdir = f"{out_dir}/scenarios/{name}"
        bench = {c["criterion"]: c for c in s["criteria"] if c["criterion"] in MAPPED}
        req = f"{sdir}/requirements.yaml"
        if not bench:
            if os.path.exists(req):
                fail(f"{name}: requirements.yaml written without a bus criterion")
            continue
        if not os.path.exists(req):
            fail(f"{name}: no requirements.yaml for {sorted(bench)}")
            continue
        report = analyse(f"{sdir}/trace.bench", f"{sdir}/analysis", [req])
        if report["bus"]["frames"] != s["frames"]:
            fail(f"{name}: cananalyze read {report['bus']['frames']} frames, the bench sent {s['frames']}")
        checks = report["checks"]
        used = set()
        for crit, c in bench.items():
            mine = [k for k in checks if MAPPED[crit].match(k["name"])]
            used.update(k["name"] for k in mine)
            if not mine:
                fail(f"{name} {crit}: no analyzer check for it")
                continue
            if any(k["estimated"] for k in mine):
                fail(f"{name} {crit}: judged on estimated latency, the bench trace has queue times")
            analyzer_pass = all(k["passed"] for k in mine)
            bench_pass = c["verdict"] == "pass"
            if c["verdict"] == "inconclusive":
                fail(f"{name} {crit}: inconclusive in a virtual-time run")
            if analyzer_pass != bench_pass:
                bad = [f"{k['name']} {k['measured']}/{k['limit']}" for k in mine if not k["passed"]]
                fail(f"{name} {crit}: bench {c['verdict']} ({c['measured']} / {c['limit']}), "
                     f"cananalyze {'pass' if analyzer_pass else 'fail'} {bad}")
            worst = max(k["measured"] for k in mine if k["measured"] is not None) * SCALE[crit]
            if abs(worst - c["measured"]) > 1e-6 * max(1.0, abs(c["measured"])):
                fail(f"{name} {crit}: bench measured {c['measured']}, cananalyze {worst}")
            compared["pass" if bench_pass else "fail"] += 1
        extra = [k["name"] for k in checks if k["name"] not in used]
        if extra:
            fail(f"{name}: checks no bench criterion maps to: {extra[:5]}")
    print(f"{out_dir}: {compared['pass']} criteria PASS and {compared['fail']} FAIL in both")
    if expect_fail_somewhere and compared["fail"] == 0:
        fail(f"{out_dir}: the strict campaign failed nothing: its limits prove nothing")
    if compared["pass"] + compared["fail"] == 0:
        fail(f"{out_dir}: nothing compared")
    return compared


work = tempfile.mkdtemp()
atexit.register(shutil.rmtree, work, True)
paper = f"{src}/fixtures/campaigns/paper.yaml"
out = f"{work}/paper"
run([hilbench, "run", paper, "--out", out, "-q", "-j", "2"], ok=(0, 2, 3))
summary = json.load(open(f"{out}/summary.json"))
if len(summary["scenarios"]) < 10:
    fail(f"paper campaign: only {len(summary['scenarios'])} scenarios")
compare(out, summary, expect_fail_somewhere=False)

# The campaign-level trace.log: one bus per scenario, agvK for scenario index K-1.
joined = analyse(f"{out}/trace.log", f"{work}/joined", [])
buses = {b["name"]: b["bus"]["frames"] for b in joined.get("buses", [])}
for s in summary["scenarios"]:
    iface = f"agv{s['index'] + 1}" if "index" in s else None
    want = s["frames"] + s["error_frames"]
    got = buses.get(iface)
    if got is None:
        fail(f"trace.log: no bus {iface} for scenario {s['name']} (buses {sorted(buses)})")
    elif got < s["frames"]:
        fail(f"trace.log: bus {iface} has {got} frames, scenario {s['name']} sent {s['frames']}")
if len(buses) != len(summary["scenarios"]):
    fail(f"trace.log: {len(buses)} buses for {len(summary['scenarios'])} scenarios")

# The shipped requirements pass on the shipped nominal run, exact and estimated.
for trace in ("trace.bench", "trace.log"):
    r = analyse(f"{out}/scenarios/nominal/{trace}", f"{work}/agv-{trace}", [f"{src}/fixtures/requirements/agv.yaml"])
    bad = [f"{c['name']} {c['measured']}/{c['limit']}" for c in r["checks"] if not c["passed"]]
    if bad:
        fail(f"agv.yaml on nominal {trace}: {len(bad)} of {len(r['checks'])} checks fail: {bad[:6]}")
    else:
        print(f"agv.yaml on nominal {trace}: {len(r['checks'])} checks pass")

# ... and fail where the run has a real fault: bus-off of wheels 2 and 4 (error frames, bus-off).
r = analyse(f"{out}/scenarios/wheels-2-4-down/trace.bench", f"{work}/agv-faulted",
            [f"{src}/fixtures/requirements/agv.yaml"])
failed = {c["name"] for c in r["checks"] if not c["passed"]}
for want in ("errors.error_frames", "errors.bus_off"):
    if want not in failed:
        fail(f"agv.yaml on wheels-2-4-down: {want} passed (failed: {sorted(failed)[:6]})")

# The same scenarios with limits between the runs' figures (the paper run measures bus load
# 37.8-48.7 %, jitter 1.0-4.1 ms, latency 11.7-35.1 ms): some scenarios FAIL, others PASS,
# and both tools must say which.
strict = open(paper).read()
subs = [(r"bus_load_max_pct: 60", "bus_load_max_pct: 40"),
        (r'jitter_max_ms: \{"\*": 5\.0\}', 'jitter_max_ms: {"*": 3.0}'),
        (r'latency_max_ms: \{"\*": 40\.0,', 'latency_max_ms: {"*": 20.0,'),
        (r"(?m)^campaign: paper$", "campaign: paper-strict")]
for pattern, replacement in subs:
    strict, count = re.subn(pattern, replacement, strict)
    if count != 1:
        raise SystemExit(f"paper.yaml changed: '{pattern}' no longer applies")
# Three scenarios are enough for the failing direction: nominal, a bus-off case, a crash.
head, body = strict.split("\nscenarios:\n", 1)
parts = re.split(r"(?m)^(?=  - name: )", body)
keep = {"nominal", "wheels-2-4-down", "blind-stop-recover"}
chosen = [p for p in parts if re.match(r"  - name: (\S+)", p) and re.match(r"  - name: (\S+)", p).group(1) in keep]
if len(chosen) != len(keep):
    raise SystemExit("paper.yaml changed: the strict variant's scenarios are not all there")
with open(f"{work}/strict.yaml", "w") as f:
    f.write(head + "\nscenarios:\n" + "".join(chosen))
sout = f"{work}/strict"
run([hilbench, "run", f"{work}/strict.yaml", "--out", sout, "-q", "-j", "2"], ok=(2,))
got = compare(sout, json.load(open(f"{sout}/summary.json")), expect_fail_somewhere=True)
if got["pass"] == 0:
    fail("the strict campaign passed nothing: a tool that always fails would agree")

if failures:
    print(f"agreement_test: {len(failures)} failures", file=sys.stderr)
    sys.exit(1)
print("agreement_test: the bench and cananalyze agree")
