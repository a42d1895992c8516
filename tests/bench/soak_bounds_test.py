#!/usr/bin/env python3
"""soak_bounds.py's bounds on planted series: each must pass where the resident set is flat
or grows by what a finished scenario must keep, and fail where it grows as it did before
the details were kept on disk (about 90 KB per scenario), by the old 16 KiB allowance, or
peaks at the end as the whole-campaign reports once did (952 MB for 1000 scenarios); and be
inconclusive, neither passing nor failing, where too few samples were taken to judge."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import soak_bounds  # noqa: E402

BASE_KB = 28000


def series(n, per_scenario_kb=0.0, end_kb=None, fds=19):
    """A sample per finished scenario: flat to a quarter, then `per_scenario_kb` more per
    scenario; with `end_kb`, a last sample (all finished, the reports being written) at it."""
    out = [(0, 9000, 5)]
    for d in range(1, n + 1):
        grown = per_scenario_kb * max(0, d - n // 4)
        out.append((d, int(BASE_KB + grown), fds))
    if end_kb is not None:
        out.append((n, end_kb, fds))
    return out


PASS, FAIL, INCONCLUSIVE = "pass", "fail", "inconclusive"

CASES = [
    # (what, samples, n, sanitized, expected outcome)
    ("flat, 1000 scenarios", series(1000), 1000, False, PASS),
    ("flat, 40 scenarios", series(40), 40, False, PASS),
    ("2.7 KB kept per scenario (measured)", series(1000, 2.7), 1000, False, PASS),
    ("the report phase within its allowance", series(1000, 2.7, end_kb=BASE_KB + 3000 + 8000), 1000, False, PASS),
    ("90 KB kept per scenario (measured before)", series(1000, 88.0), 1000, False, FAIL),
    ("16 KiB per scenario (the old allowance)", series(1000, 16.0), 1000, False, FAIL),
    ("the whole-campaign reports' peak (measured before)", series(1000, 0, end_kb=952232), 1000, False, FAIL),
    ("a peak 12 MiB above the kept data", series(1000, 0, end_kb=BASE_KB + 4000 + 12288), 1000, False, FAIL),
    ("70 descriptors open", series(40, fds=70), 40, False, FAIL),
    ("90 KB per scenario under the sanitizers (not judged)", series(1000, 88.0), 1000, True, PASS),
    ("70 descriptors under the sanitizers (judged)", series(40, fds=70), 40, True, FAIL),
    ("no samples", [], 40, False, FAIL),
    # A clean clone's CI run of 40 scenarios in 0.95 s: one warm-up sample, caught at
    # 8.9 MB on the way up, then 22 MB; judged as growth, it failed a bounded campaign.
    ("one warm-up sample on the way up (too few to judge)",
     [(0, 3000, 5), (3, 8944, 12), (14, 22380, 16), (25, 22380, 16), (37, 22400, 18), (40, 23528, 18)], 40, False,
     INCONCLUSIVE),
    # The same sparse sampling with 70 descriptors open: that bound is judged on any sample.
    ("too few samples, but 70 descriptors open",
     [(0, 3000, 5), (3, 8944, 70), (14, 22380, 16), (40, 23528, 18)], 40, False, FAIL),
    ("the same ramp sampled through the warm-up",
     [(0, 3000, 5)] + [(d, 8944 + (22380 - 8944) * d // 40, 12) for d in range(1, 40)] +
     [(d, 22380, 16) for d in range(40, 160)] + [(160, 23528, 18)], 160, False, PASS),
]

failures = 0
for what, samples, n, sanitized, expected in CASES:
    line, broken, unjudged = soak_bounds.judge(samples, n, sanitized)
    outcome = FAIL if broken else INCONCLUSIVE if unjudged else PASS
    ok = outcome == expected
    failures += 0 if ok else 1
    print(f"{'ok  ' if ok else 'FAIL'} {what}: {outcome}, expected {expected}: "
          f"{'; '.join(broken + unjudged) or 'within the bounds'}")
    if not ok:
        print(f"     {line}")
print(f"{len(CASES) - failures} of {len(CASES)} cases as expected")
sys.exit(1 if failures else 0)
