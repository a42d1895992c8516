#!/usr/bin/env bash
# One shard of a hilbench campaign per task of a Slurm job array.
#
#   sbatch --array=1-N scripts/slurm/campaign.sbatch CAMPAIGN.yaml OUT [N]
#   # once every task is done (sbatch --wait, or a job with --dependency=afterany:JOBID):
#   hilbench merge OUT/shard-* --out OUT/all
#
# Task K runs `hilbench run CAMPAIGN.yaml --shard K/N --out OUT/shard-K -q` on the CPUs
# Slurm gave it (-j SLURM_CPUS_PER_TASK, default 1). N is the array's highest task id
# unless given; give it when resubmitting single tasks (`sbatch --array=2 ... OUT 4`).
# hilbench is taken from $HILBENCH, else from PATH (sbatch passes the submitting shell's
# environment on). The task's exit status is hilbench's: 0 passed, 2 a scenario failed,
# 3 inconclusive, 1 bad input, so that sacct shows which shard failed.
#SBATCH --job-name=hilbench
#SBATCH --cpus-per-task=1
#SBATCH --output=hilbench-%A_%a.out
set -euo pipefail

if [ $# -lt 2 ] || [ $# -gt 3 ]; then
  echo "usage: sbatch --array=1-N $0 CAMPAIGN.yaml OUT [N]" >&2
  exit 1
fi
if [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
  echo "$0: not a task of a job array (submit it with sbatch --array=1-N)" >&2
  exit 1
fi
campaign=$1
out=$2
shards=${3:-${SLURM_ARRAY_TASK_MAX:-}}
shard=$SLURM_ARRAY_TASK_ID
if ! [[ "$shards" =~ ^[1-9][0-9]*$ ]] || [ "$shard" -lt 1 ] || [ "$shard" -gt "$shards" ]; then
  echo "$0: task $shard is not a shard of 1..${shards:-?} (array ids start at 1: --array=1-N)" >&2
  exit 1
fi

mkdir -p "$out"
exec "${HILBENCH:-hilbench}" run "$campaign" --out "$out/shard-$shard" --shard "$shard/$shards" \
  -j "${SLURM_CPUS_PER_TASK:-1}" -q
