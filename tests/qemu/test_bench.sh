#!/usr/bin/env bash
# ctest: the bench over SocketCAN with the sample firmware as node 2, on a real Linux CAN
# stack under QEMU; cananalyze's live capture against candump and canbusload -e on the
# same traffic. Fails (never skips) when QEMU cannot run.
set -euo pipefail
hilbench=$1 wheel_node=$2 cananalyze=$3 dbc=$4 campaign=$5
here="$(cd "$(dirname "$0")" && pwd)"
out=$("$here/boot-guest" --script "$here/guest_bench.sh" --cpus 2 --program "$hilbench" --program "$wheel_node" \
      --program "$cananalyze" --file "$here/guest_bench_verdicts.sh:bench_verdicts.sh" --file "$dbc:agv.dbc" \
      --file "$campaign:socketcan-wheel.yaml") || { echo "$out"; exit 1; }
echo "$out"
! echo "$out" | grep -q '^FAIL'
