"""Crash safety: runs killed with SIGKILL at random moments leave whole outputs or none.

Usage: test_kill.py --cananalyze BIN --hilbench BIN --log-generator BIN --workdir DIR
For each command, a first run completes and leaves its reports; then runs of the same
command are killed at seeded random moments. After each kill every report in the output
folder must be either the previous one, byte for byte, or a whole new one that parses
(JSON, XML); a candump trace must parse to its end. A stray temporary file may remain
(it is never a report's name). For hilbench the whole of --out is one set: after each kill
either every file of it (the campaign's and every scenario folder's) is the previous one
(the same inode) or every one is new, unless the kill fell within the commit step itself,
which leaves the previous files kept as .old. files (the documented residual case); and
the next run removes the temporaries the killed ones left.
"""
import argparse
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET

failures = 0


def check(condition, what):
    global failures
    if condition:
        print(f"ok   {what}")
    else:
        print(f"FAIL {what}")
        failures += 1


def snapshot(folder, names):
    out = {}
    for n in names:
        p = os.path.join(folder, n)
        out[n] = open(p, "rb").read() if os.path.exists(p) else None
    return out


def whole(name, data):
    if name.endswith(".json"):
        json.loads(data)
    elif name.endswith(".xml"):
        ET.fromstring(data)
    elif name.endswith(".html"):
        assert data.rstrip().endswith(b"</html>"), "html cut short"
    return True


def inodes(folder, names):
    out = {}
    for n in names:
        p = os.path.join(folder, n)
        out[n] = os.stat(p).st_ino if os.path.exists(p) else None
    return out


def stray(folder, kind):
    return [os.path.join(d, f) for d, _, fs in os.walk(folder) for f in fs if kind in f]


def kill_runs(label, argv, out, names, rng, runs, cananalyze, trace=None, one_set=None):
    first = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    check(first.returncode in (0, 2), f"{label}: first run completes (exit {first.returncode})")
    previous = snapshot(out, names)
    check(all(v is not None for v in previous.values()), f"{label}: first run wrote {', '.join(names)}")
    start = time.monotonic()
    subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    full_s = time.monotonic() - start
    for i in range(runs):
        delay = rng.uniform(0.0, full_s)
        before = inodes(out, one_set) if one_set else None
        p = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(delay)
        p.send_signal(signal.SIGKILL)
        p.wait()
        if one_set:
            after = inodes(out, one_set)
            changed = [n for n in one_set if after[n] != before[n]]
            residual = bool(stray(out, ".old."))
            check(len(changed) in (0, len(one_set)) or residual,
                  f"{label}: kill {i} at {delay:.2f} s: all of --out previous or all new "
                  f"({len(changed)} of {len(one_set)} replaced{', killed within the commit step' if residual else ''})")
        now = snapshot(out, names)
        for n in names:
            data = now[n]
            ok = data is not None and (data == previous[n] or whole(n, data))
            check(ok, f"{label}: kill {i} at {delay:.2f} s: {n} is the previous one or whole")
        if trace is not None and os.path.exists(os.path.join(out, trace)):
            r = subprocess.run([cananalyze, os.path.join(out, trace), "--out", os.path.join(out, "check"), "-q"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            check(r.returncode in (0, 2), f"{label}: kill {i}: {trace} parses to its end {r.stderr.strip()[:200]}")
    if one_set:
        # The next run into the folder removes what the killed ones left.
        last = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        check(last.returncode in (0, 2), f"{label}: a run after the kills completes (exit {last.returncode})")
        left = stray(out, ".tmp.")
        check(not left, f"{label}: no temporary left after the next run {left[:3]}")


def interrupt(hilbench, campaign, out):
    """SIGINT stops a campaign cleanly: finished scenarios keep their verdicts, the others
    are reported as not run, the reports are whole, and the exit status says so (130)."""
    # A first run into an empty folder: no earlier summary.json to mistake for this one's.
    shutil.rmtree(out, ignore_errors=True)
    p = subprocess.Popen([hilbench, "run", campaign, "--out", out, "-j", "1"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    # Interrupt once the first scenario has finished (its progress line; its files are only
    # staged until the campaign's set is written), so some are done and some are not.
    head = ""
    while p.poll() is None:
        line = p.stderr.readline()
        head += line
        if not line or line.startswith("[1/"):
            break
    time.sleep(0.2)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=300)
    err = head + err
    check(p.returncode == 130, f"SIGINT: exit status {p.returncode} (130 expected)")
    check("interrupted" in err, "SIGINT: says it was interrupted")
    summary = json.load(open(os.path.join(out, "summary.json")))
    verdicts = [s["verdict"] for s in summary["scenarios"]]
    with open(campaign) as f:
        expected = sum(1 for line in f if line.lstrip().startswith("- name:"))
    check(len(verdicts) == expected, f"SIGINT: all {expected} scenarios reported ({len(verdicts)})")
    check(any(v in ("pass", "fail") for v in verdicts) and "not_run" in verdicts,
          f"SIGINT: some finished, the rest not run: {verdicts}")
    junit = ET.parse(os.path.join(out, "junit.xml")).getroot()
    skipped = len(junit.findall(".//skipped"))
    check(skipped == verdicts.count("not_run"), f"SIGINT: junit.xml marks {skipped} testcases skipped")


def main():
    a = argparse.ArgumentParser()
    a.add_argument("--cananalyze", required=True)
    a.add_argument("--hilbench", required=True)
    a.add_argument("--log-generator", required=True)
    a.add_argument("--campaign", required=True)
    a.add_argument("--paper", required=True)
    a.add_argument("--workdir", required=True)
    a.add_argument("--seed", type=int, default=20261213)
    args = a.parse_args()
    rng = random.Random(args.seed)  # the test's one generator
    os.makedirs(args.workdir, exist_ok=True)
    log = os.path.join(args.workdir, "big.log")
    if not os.path.exists(log):
        subprocess.run([args.log_generator, "generate", "--out", log, "--frames", "1500000", "--seed", "3"],
                       check=True, stdout=subprocess.DEVNULL)
    reports = ["report.json", "junit.xml", "report.html"]
    out = os.path.join(args.workdir, "analysis")
    kill_runs("cananalyze", [args.cananalyze, log, "--out", out, "-q"], out, reports, rng, 6, args.cananalyze)
    out = os.path.join(args.workdir, "campaign")
    scenario_files = [f"scenarios/{s}/{f}" for s in ("drive", "supervisor-crash")
                      for f in ("trace.bench", "trace.log", "trace.pcapng", "telemetry.lcmlog", "requirements.yaml")]
    kill_runs("hilbench", [args.hilbench, "run", args.campaign, "--out", out, "-q", "-j", "1"], out,
              ["summary.json", "junit.xml", "report.html"], rng, 6, args.cananalyze, trace="trace.log",
              one_set=["summary.json", "junit.xml", "report.html", "trace.log", "trace.pcapng", "telemetry.lcmlog"]
              + scenario_files)
    interrupt(args.hilbench, args.paper, os.path.join(args.workdir, "interrupted"))
    print(f"{'all' if failures == 0 else failures} {'checks passed' if failures == 0 else 'checks failed'}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
