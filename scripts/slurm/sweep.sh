#!/usr/bin/env bash
# A sharded `tabletop reproduce` on Slurm: the learned models once, then a job array of N shards,
# then the merge once every shard has finished.
#
#   scripts/slurm/sweep.sh OUT N [reproduce options…]     e.g. sweep.sh /scratch/paper 16 --backend physics --seeds 10
#
# OUT must be on a file system every node sees. `tabletop` must be on the PATH of the nodes
# (or set TABLETOP to its path). Pass the same reproduce options to every step: they define the
# sweep, and a run's file is only taken by a sweep with the same ones.
set -euo pipefail
out=$1 shards=$2
shift 2
tabletop=${TABLETOP:-tabletop}
here=$(cd "$(dirname "$0")" && pwd)
models=$(sbatch --parsable --job-name=tabletop-models \
    --wrap "$tabletop reproduce --out $out/driver --only-models $*")
# The shard's settings travel in the environment (--export=ALL): options hold commas, which
# --export=NAME=VALUE lists cannot.
array=$(OUT="$out" SHARDS="$shards" TABLETOP="$tabletop" OPTIONS="$*" \
    sbatch --parsable --job-name=tabletop-shards --array=1-"$shards" \
    --dependency=afterok:"$models" --export=ALL "$here/shard.sbatch")
shard_dirs=$(seq -s, -f "$out/shard-%g" 1 "$shards")
merge=$(sbatch --parsable --job-name=tabletop-merge --dependency=afterok:"$array" \
    --wrap "$tabletop reproduce --out $out --models $out/driver/models --merge $shard_dirs $*")
echo "models $models, shards $array (1-$shards), merge $merge: the report will be $out/report.md"
