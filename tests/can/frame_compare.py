"""The frame-by-frame comparison the cross-check scripts beside it share.

Our side is trace_json (tests/can/trace_json.cpp): it reads a trace file and prints
{"frames": [...]} or {"error": "..."}. A script reads the same file with a peer, turns
the peer's frames into rows, and passes both with a check for one pair of frames:

    doc = read_ours(tool, path, errors)
    if doc is not None:
        compare_frames(path, "tshark", rows, doc["frames"], check, errors)
    ...
    return finish(results, errors)

check(where, row, frame, bad) calls bad(message) for each field that differs. At most 10
messages per file are kept; the script's exit status is 1 when any was.
"""
import json
import subprocess
import sys


def read_ours(tool, path, errors):
    """trace_json's document of `path`, or None (noted in `errors`) when ours rejects it."""
    res = subprocess.run([tool, str(path)], capture_output=True, text=True)
    try:
        doc = json.loads(res.stdout)
    except json.JSONDecodeError:
        errors.append(f"{path.name}: trace_json printed no JSON (exit {res.returncode}): {res.stderr.strip()}")
        print(f"{path.name}: ours FAILED")
        return None
    if "error" in doc:
        errors.append(f"{path.name}: ours rejects it: {doc['error']}")
        print(f"{path.name}: ours REJECTS it")
        return None
    return doc


def compare_frames(path, reference, rows, frames, check, errors, what="frames", note=""):
    """Compares the peer's `rows` with our `frames` one by one; prints one line, returns
    True when equal. `what` names the counted frames, `note` follows our count."""
    local = []

    def bad(message):
        local.append(f"{path.name}: {message}")

    if len(rows) != len(frames):
        bad(f"frames: {reference} {len(rows)}, ours {len(frames)}")
    for i, (row, frame) in enumerate(zip(rows, frames)):
        check(f"frame {i}", row, frame, bad)
    errors.extend(local[:10])
    print(f"{path.name}: {reference} {len(rows)} {what}, ours {len(frames)}{note}: "
          f"{'equal' if not local else 'DIFFERENT'}")
    return not local


def finish(results, errors):
    """Prints how many files agreed and the first disagreements; the exit status."""
    print(f"{sum(1 for ok in results if ok)} of {len(results)} files read with equal frames")
    if errors:
        print("\n".join(errors[:40]), file=sys.stderr)
        return 1
    return 0
