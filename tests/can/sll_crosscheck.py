#!/usr/bin/env python3
"""Cross-check of our pcap/pcapng readers on Linux cooked captures against tshark.

    python sll_crosscheck.py --tool TRACE_JSON --tshark TSHARK --workdir DIR --seed N [FILE...]
    python sll_crosscheck.py --write-fixtures DIR --seed N

Writes seeded random captures as `tcpdump -i any` / `tshark -i any` make them: classic
pcap and pcapng with LINKTYPE_LINUX_SLL (113) and LINKTYPE_LINUX_SLL2 (276), holding
classical CAN (ETH_P_CAN), CAN FD (ETH_P_CANFD) with BRS and ESI, remote and error
frames on several interfaces, mixed with IPv4 and ARP packets of other interfaces. Reads
each with tshark (-T fields) and with ours, and compares the CAN frames one by one:
time (exact, to the ns of the file), interface index (SLL2), identifier, format, kind,
length, data, BRS and ESI. Exits 1 on any disagreement.
"""
import argparse
import random
import struct
import subprocess
import sys
from pathlib import Path

from frame_compare import compare_frames, finish, read_ours

FD_LENGTHS = [0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64]
CAN_EFF, CAN_RTR, CAN_ERR = 0x80000000, 0x40000000, 0x20000000


def random_packets(rng, count):
    """(time_ns, ifindex, protocol, payload, expected) where expected is None for non-CAN."""
    out = []
    t = 1_765_000_000_000_000_000 + rng.randrange(10**9)
    for _ in range(count):
        t += rng.randrange(1, 3_000_000)
        ifindex = rng.choice([3, 4, 7])
        r = rng.random()
        ext = rng.random() < 0.3
        ident = rng.randrange(1 << 29) if ext else rng.randrange(1 << 11)
        can_id = ident | (CAN_EFF if ext else 0)
        if r < 0.1:
            out.append((t, 2, 0x0800, bytes([0x45]) + bytes(rng.randrange(256) for _ in range(39)), None))
        elif r < 0.13:
            out.append((t, 2, 0x0806, bytes(28), None))
        elif r < 0.18:
            payload = struct.pack("<IB3x8s", CAN_ERR | 0x88, 8, bytes([0, 0, 0x08, 0x02, 0, 0, 0, 0]))
            out.append((t, ifindex, 0x000C, payload, dict(kind="error")))
        elif r < 0.25:
            n = rng.randrange(9)
            payload = struct.pack("<IB3x8s", can_id | CAN_RTR, n, bytes(8))
            out.append((t, ifindex, 0x000C, payload, dict(kind="remote", id=ident, ext=ext, dlc=n)))
        elif r < 0.55:
            n = rng.choice(FD_LENGTHS)
            data = bytes(rng.randrange(256) for _ in range(n))
            brs, esi = rng.random() < 0.5, rng.random() < 0.2
            flags = (1 if brs else 0) | (2 if esi else 0) | (4 if rng.random() < 0.5 else 0)
            payload = struct.pack("<IBBxx64s", can_id, n, flags, data)
            out.append((t, ifindex, 0x000D, payload, dict(kind="data", id=ident, ext=ext, fd=True, brs=brs, esi=esi,
                                                          data=data.hex().upper())))
        else:
            n = rng.randrange(9)
            data = bytes(rng.randrange(256) for _ in range(n))
            payload = struct.pack("<IB3x8s", can_id, n, data)
            out.append((t, ifindex, 0x000C, payload, dict(kind="data", id=ident, ext=ext, fd=False, dlc=n,
                                                          data=data.hex().upper())))
    return out


def cooked(linktype, ifindex, protocol, payload):
    if linktype == 113:
        return struct.pack(">HHH8sH", 0, 280 if protocol in (0x0C, 0x0D) else 1, 0, b"", protocol) + payload
    return struct.pack(">HHIHBB8s", protocol, 0, ifindex, 280 if protocol in (0x0C, 0x0D) else 1, 0, 0, b"") + payload


def write_pcap(path, linktype, packets, nanoseconds):
    out = bytearray(struct.pack("<IHHiIII", 0xA1B23C4D if nanoseconds else 0xA1B2C3D4, 2, 4, 0, 0, 262144, linktype))
    for t, ifindex, protocol, payload, _ in packets:
        p = cooked(linktype, ifindex, protocol, payload)
        frac = t % 10**9 if nanoseconds else (t % 10**9) // 1000
        out += struct.pack("<IIII", t // 10**9, frac, len(p), len(p)) + p
    Path(path).write_bytes(bytes(out))


def block(block_type, body):
    body += b"\0" * (-len(body) % 4)
    n = 12 + len(body)
    return struct.pack("<II", block_type, n) + body + struct.pack("<I", n)


def write_pcapng(path, linktype, packets):
    out = bytearray(block(0x0A0D0D0A, struct.pack("<IHHq", 0x1A2B3C4D, 1, 0, -1)))
    name = b"any"
    opts = struct.pack("<HH", 2, len(name)) + name + b"\0" * (-len(name) % 4)
    opts += struct.pack("<HHB3x", 9, 1, 9) + struct.pack("<HH", 0, 0)
    out += block(1, struct.pack("<HHI", linktype, 0, 0) + opts)
    for t, ifindex, protocol, payload, _ in packets:
        p = cooked(linktype, ifindex, protocol, payload)
        out += block(6, struct.pack("<IIIII", 0, t >> 32, t & 0xFFFFFFFF, len(p), len(p)) + p)
    Path(path).write_bytes(bytes(out))


FIELDS = ["frame.time_epoch", "sll.ifindex", "sll.ltype", "can.id", "can.flags.xtd", "can.flags.rtr",
          "can.flags.err", "can.len", "canfd.flags.brs", "canfd.flags.esi", "data.data", "frame.protocols"]


def tshark_frames(tshark, path):
    cmd = [tshark, "-r", str(path), "-T", "fields", "-E", "separator=|", "-E", "occurrence=f"]
    for f in FIELDS:
        cmd += ["-e", f]
    res = subprocess.run(cmd, capture_output=True, text=True, check=True)
    rows = []
    for line in res.stdout.splitlines():
        v = dict(zip(FIELDS, line.split("|")))
        if ":can" not in v["frame.protocols"]:
            continue
        rows.append(v)
    return rows


def truthy(s):
    return s in ("1", "True", "true")


def check_frame(where, v, o, bad):
    sec, _, frac = v["frame.time_epoch"].partition(".")
    t = int(sec) * 10**9 + int((frac + "000000000")[:9])
    if t != o["t"]:
        bad(f"{where}: time tshark {t}, ours {o['t']}")
    if v["sll.ifindex"] and v["sll.ifindex"] != o["if"]:
        bad(f"{where}: interface tshark {v['sll.ifindex']}, ours {o['if']}")
    err = truthy(v["can.flags.err"])
    if err != (o["kind"] == "error"):
        bad(f"{where}: error frame tshark {err}, ours {o['kind']}")
        return
    if err:
        return
    fd = v["sll.ltype"] in ("0x000d", "0x0d", "13")
    checks = [("fd", fd, o["fd"]), ("id", int(v["can.id"], 0) if v["can.id"] else None, o["id"]),
              ("ext", truthy(v["can.flags.xtd"]), o["ext"])]
    rtr = truthy(v["can.flags.rtr"])
    checks.append(("remote", rtr, o["kind"] == "remote"))
    length = int(v["can.len"]) if v["can.len"] else 0
    checks.append(("length", length, o["dlc"] if rtr else len(o["data"]) // 2))
    if not rtr:
        checks.append(("data", v["data.data"].replace(":", "").upper(), o["data"]))
    if fd:
        checks += [("brs", truthy(v["canfd.flags.brs"]), o["brs"]), ("esi", truthy(v["canfd.flags.esi"]), o["esi"])]
    for name, a, b in checks:
        if a != b:
            bad(f"{where}: {name} tshark {a!r}, ours {b!r}")


def compare(path, tool, tshark, errors):
    doc = read_ours(tool, path, errors)
    if doc is None:
        return False
    return compare_frames(path, "tshark", tshark_frames(tshark, path), doc["frames"], check_frame, errors,
                          what="CAN frames")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tool")
    ap.add_argument("--tshark")
    ap.add_argument("--workdir")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--write-fixtures", metavar="DIR")
    ap.add_argument("files", nargs="*")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    if args.write_fixtures:
        out = Path(args.write_fixtures)
        write_pcap(out / "cooked-sll.pcap", 113, random_packets(rng, 30), False)
        write_pcapng(out / "cooked-sll2-any.pcapng", 276, random_packets(rng, 30))
        return 0
    work = Path(args.workdir)
    work.mkdir(parents=True, exist_ok=True)
    files = []
    for name, kind, linktype, ns in [("sll.pcap", "pcap", 113, False), ("sll2.pcap", "pcap", 276, True),
                                     ("sll-ns.pcap", "pcap", 113, True), ("sll.pcapng", "pcapng", 113, None),
                                     ("sll2.pcapng", "pcapng", 276, None)]:
        packets = random_packets(rng, 400)
        if kind == "pcap":
            write_pcap(work / name, linktype, packets, ns)
        else:
            write_pcapng(work / name, linktype, packets)
        files.append(work / name)
    files += [Path(f) for f in args.files]
    errors = []
    return finish([compare(f, args.tool, args.tshark, errors) for f in files], errors)


if __name__ == "__main__":
    sys.exit(main())
