#!/usr/bin/env python3
"""Cross-check of our PEAK TRC reader against python-can's TRCReader.

    python trc_crosscheck.py --tool TRACE_JSON --workdir DIR --seed N [FILE.trc...]
    python trc_crosscheck.py --write-fixtures DIR --seed N

Writes seeded random TRC files of every version (2.1 and 1.0 by python-can's TRCWriter,
the others by the writer below in PEAK's layouts: 1.1, 1.2, 1.3, 2.0 with the 'l' length
column, 2.1 with CAN FD types, remote frames, error frames, status lines and bus
information lines), reads each with both readers and compares every frame: bus,
identifier, format, kind, DLC, data, FD flags, direction, and the time to 2 us
(python-can turns the start time into float seconds through a timedelta, which rounds to
the microsecond, and adds float milliseconds).

Differences by design, checked separately: python-can's BRS and ESI flags of the types FE
and BI differ from PEAK's definition (FE: ESI, BI: BRS and ESI), so its pair is mapped
back to the type; python-can skips 2.x error frames (ER), we read
them as error frames; python-can reads 1.2 with the 1.0 layout, so 1.2 files are compared
with the frames the writer put in.
Exits 1 on any disagreement.
"""
import argparse
import random
import sys
from datetime import datetime, timedelta, timezone
from pathlib import Path

import can
from can.io.trc import TRCFileVersion

from frame_compare import compare_frames, finish, read_ours

FD_LENGTHS = [0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64]
# python-can 4.6 sets BRS for the types FB and FE and ESI for FE and BI; PEAK defines FB
# as BRS, FE as ESI and BI as both. Its (brs, esi) pair names the type; this maps the
# type to PEAK's pair.
PEAK_FLAGS = {(False, False): (False, False), (True, False): (True, False),
              (True, True): (False, True), (False, True): (True, True)}
EPOCH_1899 = datetime(1899, 12, 30, tzinfo=timezone.utc)


def random_frames(rng, count, fd=False, remote=False, errors=False):
    """(ms offset, kind, bus, id, ext, dlc, data, dir, fd type) tuples in time order."""
    out = []
    ms = 0.0
    for _ in range(count):
        ms += rng.choice([0.1, 1.0, 2.5, 10.0, 0.7])
        bus = rng.randrange(1, 4)
        ext = rng.random() < 0.3
        ident = rng.randrange(1 << 29) if ext else rng.randrange(1 << 11)
        direction = "Rx" if rng.random() < 0.7 else "Tx"
        r = rng.random()
        if errors and r < 0.05:
            out.append((round(ms, 3), "error", bus, 0, False, 0, b"", direction, None))
        elif remote and r < 0.12:
            out.append((round(ms, 3), "remote", bus, ident, ext, rng.randrange(9), b"", direction, None))
        elif fd and r < 0.45:
            n = rng.choice(FD_LENGTHS)
            out.append((round(ms, 3), "fd", bus, ident, ext, FD_LENGTHS.index(n),
                        bytes(rng.randrange(256) for _ in range(n)), direction, rng.choice(["FD", "FB", "FE", "BI"])))
        else:
            n = rng.randrange(9)
            out.append((round(ms, 3), "data", bus, ident, ext, n, bytes(rng.randrange(256) for _ in range(n)),
                        direction, None))
    return out


def id_text(ident, ext):
    return f"{ident:08X}" if ext else f"{ident:04X}"


def hexbytes(b):
    return " ".join(f"{x:02X}" for x in b)


def start_days(rng):
    return f"{46006 + rng.random():.10f}"


def write_v1(path, frames, version, start):
    lines = [f";$FILEVERSION={version}", f";$STARTTIME={start}", ";", ";   Message   Time   ...", ";"]
    for n, (ms, kind, bus, ident, ext, dlc, data, direction, _) in enumerate(frames, 1):
        payload = "RTR" if kind == "remote" else hexbytes(data)
        if version == "1.1":
            lines.append(f"{n:>6}) {ms:11.1f}  {direction:<5} {id_text(ident, ext):>8}  {dlc}  {payload}")
        elif version == "1.2":
            lines.append(f"{n:>6}) {ms:11.1f} {bus}  {direction:<5} {id_text(ident, ext):>8}  {dlc}  {payload}")
        else:
            lines.append(f"{n:>6}) {ms:11.1f} {bus}  {direction:<5} {id_text(ident, ext):>8} -  {dlc}  {payload}")
        if n % 17 == 0:  # a warning line: skipped by both
            fields = {"1.1": "", "1.2": "1  ", "1.3": "1  "}[version]
            lines.append(f"{n:>6}) {ms:11.1f} {fields}Warng  FFFFFFFF {'-  ' if version == '1.3' else ''}4  00 00 00 08  BUSHEAVY")
    Path(path).write_text("\r\n".join(lines) + "\r\n")


def write_v20(path, frames, start):
    lines = [";$FILEVERSION=2.0", f";$STARTTIME={start}", ";$COLUMNS=N,O,T,I,d,l,D", ";"]
    for n, (ms, kind, bus, ident, ext, dlc, data, direction, fdtype) in enumerate(frames, 1):
        t = fdtype or ("RR" if kind == "remote" else "DT")
        length = dlc if kind == "remote" else len(data)
        lines.append(f"{n:>7} {ms:13.3f} {t} {id_text(ident, ext):>8} {direction} {length:<2} {hexbytes(data)}".rstrip())
    Path(path).write_text("\r\n".join(lines) + "\r\n")


def write_v21(path, frames, start):
    lines = [";$FILEVERSION=2.1", f";$STARTTIME={start}", ";$COLUMNS=N,O,T,B,I,d,R,L,D", ";"]
    for n, (ms, kind, bus, ident, ext, dlc, data, direction, fdtype) in enumerate(frames, 1):
        if kind == "error":
            lines.append(f"{n:>7} {ms:13.3f} ER {bus:>2} {'-':>8} {direction} -  5    04 00 08 00 00")
            continue
        t = fdtype or ("RR" if kind == "remote" else "DT")
        lines.append(f"{n:>7} {ms:13.3f} {t} {bus:>2} {id_text(ident, ext):>8} {direction} -  {dlc:<4} {hexbytes(data)}".rstrip())
        if n % 23 == 0:
            lines.append(f"{n:>7} {ms:13.3f} ST {bus:>2} {'-':>8} Rx -  4    00 00 00 08")
    Path(path).write_text("\r\n".join(lines) + "\r\n")


def write_pycan(path, frames, version):
    with can.TRCWriter(str(path)) as w:
        w.file_version = version
        base = 1_765_000_000.0
        for ms, kind, bus, ident, ext, dlc, data, direction, _ in frames:
            w.on_message_received(can.Message(timestamp=base + ms / 1000, arbitration_id=ident, is_extended_id=ext,
                                              data=data, channel=bus - 1, is_rx=direction == "Rx"))


def compare(path, tool, errors, expected=None):
    """(equal, error frames of ours)."""
    doc = read_ours(tool, path, errors)
    if doc is None:
        return False, 0
    mine_all = doc["frames"]
    mine = [o for o in mine_all if o["kind"] != "error"]
    if expected is None:
        reference = "python-can"
        theirs = [m for m in can.TRCReader(str(path))]
        rows = [dict(t=round(m.timestamp * 1e9), bus=m.channel, id=m.arbitration_id, ext=m.is_extended_id,
                     kind="remote" if m.is_remote_frame else "data", dlc=m.dlc, data=bytes(m.data).hex().upper(),
                     fd=m.is_fd, dir="R" if m.is_rx else "T",
                     **dict(zip(("brs", "esi"), PEAK_FLAGS[(m.bitrate_switch, m.error_state_indicator)])))
                for m in theirs]
    else:
        reference = "the writer"
        start = expected["start_ns"]
        rows = [dict(t=start + round(ms * 1e6), bus=bus, id=ident, ext=ext, kind=kind if kind != "fd" else "data",
                     dlc=dlc, data=data.hex().upper(), fd=kind == "fd", brs=fd in ("FB", "BI"), esi=fd in ("FE", "BI"),
                     dir=direction[0]) for ms, kind, bus, ident, ext, dlc, data, direction, fd in expected["frames"]
                if kind != "error"]

    def check(where, m, o, bad):
        if abs(m["t"] - o["t"]) > 2000:
            bad(f"{where}: time {reference} {m['t']} ns, ours {o['t']} ns")
        fields = ["bus", "id", "ext", "kind", "fd", "brs", "esi"]
        if doc.get("version", 0) >= 101:
            fields.append("dir")
        if m["kind"] == "remote" or not m["fd"]:
            fields.append("dlc")
        if m["kind"] == "data":
            fields.append("data")
        for f in fields:
            a = m[f]
            b = int(o["if"]) if f == "bus" else o[f]
            if a != b:
                bad(f"{where}: {f} {reference} {a!r}, ours {b!r}")

    n_err = len(mine_all) - len(mine)
    ok = compare_frames(path, reference, rows, mine, check, errors, note=f" (+ {n_err} error frames)")
    return ok, n_err


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tool")
    ap.add_argument("--workdir")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--write-fixtures", metavar="DIR")
    ap.add_argument("files", nargs="*")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    if args.write_fixtures:
        out = Path(args.write_fixtures)
        write_v21(out / "peak-v2.1.trc", random_frames(rng, 40, fd=True, remote=True, errors=True), start_days(rng))
        write_v1(out / "peak-v1.3.trc", random_frames(rng, 30, remote=True), "1.3", start_days(rng))
        return 0
    work = Path(args.workdir)
    work.mkdir(parents=True, exist_ok=True)
    errors = []
    results = []
    for name, version in [("pycan-v2.1.trc", TRCFileVersion.V2_1), ("pycan-v1.0.trc", TRCFileVersion.V1_0)]:
        frames = random_frames(rng, 500)
        if version == TRCFileVersion.V1_0:
            frames = [f[:2] + (1,) + f[3:] for f in frames]  # 1.0 has one bus
        write_pycan(work / name, frames, version)
        results.append(compare(work / name, args.tool, errors))
    for version in ["1.1", "1.3"]:
        frames = random_frames(rng, 400, remote=True)
        if version == "1.1":
            frames = [f[:2] + (1,) + f[3:] for f in frames]
        write_v1(work / f"own-v{version}.trc", frames, version, start_days(rng))
        results.append(compare(work / f"own-v{version}.trc", args.tool, errors))
    frames = random_frames(rng, 400, remote=True)
    start = start_days(rng)
    write_v1(work / "own-v1.2.trc", frames, "1.2", start)
    start_ns = round((EPOCH_1899 + timedelta(days=float(start)) - datetime(1970, 1, 1, tzinfo=timezone.utc))
                     / timedelta(microseconds=1)) * 1000
    results.append(compare(work / "own-v1.2.trc", args.tool, errors, {"frames": frames, "start_ns": start_ns}))
    frames = [f[:2] + (1,) + f[3:] for f in random_frames(rng, 400, fd=True, remote=True)]
    write_v20(work / "own-v2.0.trc", frames, start_days(rng))
    results.append(compare(work / "own-v2.0.trc", args.tool, errors))
    frames = random_frames(rng, 600, fd=True, remote=True, errors=True)
    write_v21(work / "own-v2.1.trc", frames, start_days(rng))
    ok, n_err = compare(work / "own-v2.1.trc", args.tool, errors)
    results.append((ok, n_err))
    want = sum(1 for f in frames if f[1] == "error")
    if n_err != want:
        errors.append(f"own-v2.1.trc: {want} ER lines written, ours read {n_err} error frames")
    for f in args.files:
        results.append(compare(Path(f), args.tool, errors))
    return finish([ok for ok, _ in results], errors)


if __name__ == "__main__":
    sys.exit(main())
