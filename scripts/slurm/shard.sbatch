#!/usr/bin/env bash
# One shard of a sweep (a task of the array that scripts/slurm/sweep.sh submits). Slurm numbers
# the tasks 1..N here (--array=1-N), as --shard does.
#SBATCH --cpus-per-task=4
#SBATCH --time=24:00:00
set -euo pipefail
# A task that is requeued finds its finished runs in its folder and goes on from there.
exec "$TABLETOP" reproduce --out "$OUT/shard-$SLURM_ARRAY_TASK_ID" \
    --models "$OUT/driver/models" \
    --shard "$SLURM_ARRAY_TASK_ID/$SHARDS" \
    --threads "${SLURM_CPUS_PER_TASK:-1}" $OPTIONS
