#!/usr/bin/env python3
"""Decodes every message of an LCM log with the Python telemetry types (lcm-gen -p).

Usage: check_telemetry_log.py PYTHON_TYPES_DIR LOG [TYPE...]

Each event is matched to its type by the 8-byte fingerprint it starts with, as lcm-spy
does, and decoded whole. Fails (exit 1, LOG: event N on CHANNEL: why) on an event no type
decodes, and when a TYPE named on the command line never occurs. The log is read by hand
(28-byte event header, big-endian: sync word, event number, time in us, channel and data
lengths; LCM's log file format): Debian packages no Python LCM module.
"""
import struct
import sys


def events(path):
    with open(path, "rb") as f:
        data = f.read()
    at = 0
    while at < len(data):
        if len(data) - at < 28:
            raise SystemExit(f"{path}: byte {at}: error: truncated event header")
        sync, number, utime, channel_len, data_len = struct.unpack_from(">IqqII", data, at)
        if sync != 0xEDA1DA01:
            raise SystemExit(f"{path}: byte {at}: error: no LCM sync word (0x{sync:08x})")
        at += 28
        channel = data[at:at + channel_len].decode("utf-8", "replace")
        at += channel_len
        payload = data[at:at + data_len]
        if len(payload) != data_len:
            raise SystemExit(f"{path}: byte {at}: error: truncated event {number}")
        at += data_len
        yield number, utime, channel, payload


def main():
    if len(sys.argv) < 3:
        raise SystemExit(__doc__)
    sys.path.insert(0, sys.argv[1])
    import agvlcm  # noqa: E402 (generated into the build tree)

    types = {}
    for name in dir(agvlcm):
        t = getattr(agvlcm, name)
        if hasattr(t, "_get_packed_fingerprint"):
            types[t._get_packed_fingerprint()] = t
    seen = {}
    for number, _, channel, payload in events(sys.argv[2]):
        t = types.get(payload[:8])
        if t is None:
            raise SystemExit(f"{sys.argv[2]}: event {number} on {channel}: error: no agvlcm type has fingerprint "
                             f"0x{payload[:8].hex()}")
        try:
            t.decode(payload)
        except Exception as e:  # the generated decoder's own error
            raise SystemExit(f"{sys.argv[2]}: event {number} on {channel}: error: {t.__name__} does not decode: {e}")
        seen[t.__name__] = seen.get(t.__name__, 0) + 1
    for want in sys.argv[3:]:
        if want not in seen:
            raise SystemExit(f"{sys.argv[2]}: error: no message of type {want}")
    print(" ".join(f"{k}={v}" for k, v in sorted(seen.items())))


if __name__ == "__main__":
    main()
