#!/usr/bin/env bash
# `umwelt reproduce --factorial` on a Slurm cluster as an array job: task K
# of N runs shard K/N of every arm's sweep (trials whose number is K mod N)
# on an embedded server and writes OUT/shard-K; merge.sbatch then joins the
# shards, runs the confirmation on fresh seed sets and writes
# OUT/merged/FACTORIAL.md. deploy/slurm/submit.sh --factorial submits both;
# by hand:
#
#   sbatch --array=0-3 deploy/slurm/factorial.sbatch [OUT [REPS]]
#
# OUT defaults to ./factorial-out, REPS (runs per setting) to the paper's
# 15. `umwelt` is found on PATH, else in build/bin of this checkout (set
# UMWELT to override). A task that is requeued resumes its shard.
#SBATCH --job-name=umwelt-factorial
#SBATCH --cpus-per-task=2
#SBATCH --mem=1G
#SBATCH --time=04:00:00
#SBATCH --output=umwelt-factorial-%A_%a.log
#SBATCH --requeue
set -euo pipefail

if [ -z "${SLURM_ARRAY_TASK_ID:-}" ] || [ -z "${SLURM_ARRAY_TASK_COUNT:-}" ]; then
  echo "factorial.sbatch: run as an array job (sbatch --array=0-N ...)" >&2
  exit 2
fi
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=${SLURM_SUBMIT_DIR:-$here/../..}
umwelt=${UMWELT:-$(command -v umwelt || echo "$root/build/bin/umwelt")}
out=${1:-factorial-out}
reps=${2:-15}
min=${SLURM_ARRAY_TASK_MIN:-0}
shard=$((SLURM_ARRAY_TASK_ID - min))
dir="$out/shard-$shard"
resume=()
if [ -d "$dir" ]; then resume=(--resume); fi
mkdir -p "$out"
exec "$umwelt" reproduce --factorial --reps "$reps" --out "$dir" --shard "$shard/$SLURM_ARRAY_TASK_COUNT" "${resume[@]}"
