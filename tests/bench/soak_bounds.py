#!/usr/bin/env python3
"""The soak's resource bounds (tests/bench/soak_test.sh), judged on its samples.

  soak_bounds.py SAMPLES N

SAMPLES has one line per sample of hilbench's /proc: "DONE RSS_KB FDS" (scenarios finished,
resident set, open descriptors). N is the number of scenarios of the campaign.

What the campaign must keep of a finished scenario until its reports are written is what
the tables of the reports show: its ScenarioResult (about 0.9 KB), its verdicts with their
one-line evidence (about 0.2 KB each, 5 here) and its folder's five staged temporaries in
the run's set (their paths, about 1.1 KB); its details (path, load series, events,
per-message figures, signals, floor plan, excerpts) wait on disk (DetailStore). That is
about 2.5 KB; the bound allows KEPT_KIB = 4 KiB per scenario. Hence:
  - growth: while the scenarios run, after warm-up (from the first finished scenario to a
    quarter), the resident set grows by at most KEPT_KIB per scenario finished since, plus
    SLACK_KIB for the allocator (the two scenario threads' arenas keep freed blocks, so a
    later sample may sit higher by a part of one scenario's working set);
  - peak: with the reports written (a scenario's part at a time, its details read back
    only then), the resident set never exceeds the warm-up peak plus KEPT_KIB per scenario
    plus REPORT_KIB for the report writing;
  - open descriptors never above 64 (each scenario's files are closed when it ends).
The resident-set bounds are judged only on at least MIN_SAMPLES samples in warm-up and as
many while running: a base taken from one sample caught while the first scenarios still
fill their arenas (8.9 MB against the 22 MB that follow) makes a later sample look like
growth. Too few samples is no verdict on the growth either way: it is inconclusive, and
says how many were taken (soak_test.sh then runs a longer campaign).
Under the sanitizers (AGV_SANITIZED) the resident-set bounds are not judged.
Exit 0 when within the bounds, 1 with the reason when a bound is broken, 3 when no bound is
broken but the resident set could not be judged (too few samples).
"""
import os
import sys

KEPT_KIB = 4
SLACK_KIB = 4096
REPORT_KIB = 8192
MAX_FDS = 64
MIN_SAMPLES = 3


INCONCLUSIVE = 3


def judge(samples, n, sanitized=False):
    """The figures line, the list of bounds broken and the list of bounds that could not be
    judged (each with its reason)."""
    if not samples:
        return "no samples", ["no samples"], []
    warm = [kb for d, kb, _ in samples if 1 <= d < n // 4]
    running = [kb for d, kb, _ in samples if n // 4 <= d < n]
    base = max(warm or [samples[0][1]])
    top_running = max(running or [base])
    top = max(kb for _, kb, _ in samples)
    fds = max(f for _, _, f in samples)
    growth_allowed = KEPT_KIB * (n - n // 4) + SLACK_KIB
    peak_allowed = base + KEPT_KIB * n + REPORT_KIB
    line = (f"bench soak: {n} scenarios, {len(samples)} samples; RSS warm-up max {base} kB, while running max "
            f"{top_running} kB (growth {top_running - base} kB, allowed {growth_allowed} kB), overall max {top} kB "
            f"(allowed {peak_allowed} kB); open descriptors max {fds}")
    broken = []
    unjudged = []
    if fds > MAX_FDS:
        broken.append(f"{fds} descriptors open")
    if not sanitized and (len(warm) < MIN_SAMPLES or len(running) < MIN_SAMPLES):
        unjudged.append(f"too few samples to judge the resident set: {len(warm)} in warm-up (scenarios 1 to "
                      f"{n // 4 - 1} finished), {len(running)} while running, at least {MIN_SAMPLES} each wanted; "
                      f"run more scenarios")
    elif not sanitized:
        if top_running - base > growth_allowed:
            broken.append(f"resident set grew by {top_running - base} kB after warm-up, allowed {growth_allowed} kB")
        if top > peak_allowed:
            broken.append(f"resident set peaked at {top} kB, allowed {peak_allowed} kB")
    return line, broken, unjudged


def main():
    samples = [tuple(map(int, l.split())) for l in open(sys.argv[1]) if len(l.split()) == 3]
    n = int(sys.argv[2])
    sanitized = bool(os.environ.get("AGV_SANITIZED"))
    line, broken, unjudged = judge(samples, n, sanitized)
    print(line)
    if sanitized:
        print("note: under the sanitizers the resident-set bounds are not judged")
    for b in broken:
        print(f"FAIL: {b}")
    for u in unjudged:
        print(f"INCONCLUSIVE: {u}")
    return 1 if broken else INCONCLUSIVE if unjudged else 0


if __name__ == "__main__":
    sys.exit(main())
