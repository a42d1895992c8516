#!/usr/bin/env bash
# ctest: two real wheel nodes on one SocketCAN interface. The sample firmware plays nodes 2
# and 3 on can1, the bench on can0 emulates the rest (fixtures/campaigns/
# socketcan-two-wheels.yaml), on a real Linux CAN stack under QEMU. Fails (never skips)
# when QEMU cannot run.
set -euo pipefail
hilbench=$1 wheel_node=$2 cananalyze=$3 dbc=$4 campaign=$5
here="$(cd "$(dirname "$0")" && pwd)"
out=$("$here/boot-guest" --script "$here/guest_bench_two.sh" --cpus 2 --program "$hilbench" --program "$wheel_node" \
      --program "$cananalyze" --file "$here/guest_bench_verdicts.sh:bench_verdicts.sh" --file "$dbc:agv.dbc" \
      --file "$campaign:socketcan-two-wheels.yaml") || { echo "$out"; exit 1; }
echo "$out"
! echo "$out" | grep -q '^FAIL'
