#!/usr/bin/env python3
"""trace_json with one bit changed: runs $TRACE_JSON FILE and flips the lowest bit of the
first data byte of the first frame that has data. The cross-check scripts must report the
frame as different when given this as --tool (tests/can/CMakeLists.txt)."""
import json
import os
import subprocess
import sys

res = subprocess.run([os.environ["TRACE_JSON"], *sys.argv[1:]], capture_output=True, text=True)
doc = json.loads(res.stdout)
for frame in doc.get("frames", []):
    if frame.get("data"):
        first = int(frame["data"][:2], 16) ^ 1
        frame["data"] = f"{first:02X}" + frame["data"][2:]
        break
print(json.dumps(doc))
sys.exit(res.returncode)
