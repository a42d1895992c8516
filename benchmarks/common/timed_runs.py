#!/usr/bin/env python3
"""Times a command run by run, the shell benchmarks' side of benchmarks/common/bench_stats.hpp:
each run's wall-clock time (monotonic), CPU time (user + system of the child, from wait4's
rusage) and peak RSS, then the median of the runs with min and max beside it (the median
of an even count is the lower middle run). The figure is always the median, never the
best run.

usage: timed_runs.py [--runs N] [--label L] [--count C] [--ok 0,2] -- COMMAND ARGS...

  --runs N   timed runs (at least 5; default 5)
  --count C  items each run processes (frames, simulated seconds): rates C / time are
             printed too, median first
  --ok LIST  exit statuses that count as success (default 0)
  "{run}" in an argument of COMMAND is replaced by the run's number (1, 2, ...).

Last lines (machine-readable, one per figure):
  L wall_s MEDIAN MIN MAX
  L cpu_s MEDIAN MIN MAX
  L rss_mb MEDIAN MIN MAX
  L wall_rate MEDIAN MIN MAX   (with --count)
  L cpu_rate MEDIAN MIN MAX    (with --count)
"""
import argparse
import os
import subprocess
import sys
import time


def summary(values):
    s = sorted(values)
    return s[(len(s) - 1) // 2], s[0], s[-1]


def main():
    argv = sys.argv[1:]
    if "--" not in argv:
        sys.exit(__doc__)
    cut = argv.index("--")
    p = argparse.ArgumentParser(usage=__doc__)
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--label", default="run")
    p.add_argument("--count", type=float, default=0)
    p.add_argument("--ok", default="0")
    a = p.parse_args(argv[:cut])
    cmd = argv[cut + 1:]
    if a.runs < 5 or not cmd:
        sys.exit("timed_runs.py: at least 5 runs and a command are needed")
    ok = {int(x) for x in a.ok.split(",")}
    walls, cpus, rss = [], [], []
    for i in range(a.runs):
        start = time.monotonic()
        child = subprocess.Popen([c.replace("{run}", str(i + 1)) for c in cmd])
        _, status, usage = os.wait4(child.pid, 0)
        wall = time.monotonic() - start
        code = os.waitstatus_to_exitcode(status)
        if code not in ok:
            sys.exit(f"timed_runs.py: {' '.join(cmd)} exited with status {code}")
        walls.append(wall)
        cpus.append(usage.ru_utime + usage.ru_stime)
        rss.append(usage.ru_maxrss / 1024)
        print(f"{a.label} run {i + 1}: {wall:.3f} s wall, {cpus[-1]:.3f} s CPU, {rss[-1]:.1f} MB peak RSS", file=sys.stderr)
    rows = [("wall_s", walls), ("cpu_s", cpus), ("rss_mb", rss)]
    if a.count > 0:
        rows.append(("wall_rate", [a.count / w for w in walls]))
        rows.append(("cpu_rate", [a.count / c if c > 0 else 0 for c in cpus]))
    for name, values in rows:
        m, lo, hi = summary(values)
        print(f"{a.label} {name} {m:.6g} {lo:.6g} {hi:.6g}")


main()
