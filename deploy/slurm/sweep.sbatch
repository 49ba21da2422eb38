#!/usr/bin/env bash
# A sweep on a Slurm cluster as an array job: task K of N runs shard K/N of
# the spec (trials whose number is K mod N) on an embedded server and
# writes OUT/shard-K. deploy/slurm/submit.sh submits it together with the
# merge step; to submit it by hand:
#
#   sbatch --array=0-3 deploy/slurm/sweep.sbatch [SPEC [OUT]]
#
# SPEC defaults to the image's paper-rl spec (or this checkout's), OUT to
# ./sweep-out. `umwelt` is found on PATH, else in build/bin of this
# checkout (set UMWELT to override). A task that is requeued resumes its
# shard.
#SBATCH --job-name=umwelt-sweep
#SBATCH --cpus-per-task=1
#SBATCH --mem=512M
#SBATCH --time=04:00:00
#SBATCH --output=umwelt-sweep-%A_%a.log
#SBATCH --requeue
set -euo pipefail

if [ -z "${SLURM_ARRAY_TASK_ID:-}" ] || [ -z "${SLURM_ARRAY_TASK_COUNT:-}" ]; then
  echo "sweep.sbatch: run as an array job (sbatch --array=0-N ...)" >&2
  exit 2
fi
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
# Under sbatch the script runs from a copy; SLURM_SUBMIT_DIR is where it
# was submitted.
root=${SLURM_SUBMIT_DIR:-$here/../..}
umwelt=${UMWELT:-$(command -v umwelt || echo "$root/build/bin/umwelt")}
default_spec=/usr/local/share/umwelt/sweeps/paper-rl.txtpb
[ -f "$default_spec" ] || default_spec=$root/deploy/sweeps/paper-rl.txtpb
spec=${1:-$default_spec}
out=${2:-sweep-out}

# Array ids need not start at 0 (--array=1-4): the shard is the task's
# place in the array.
min=${SLURM_ARRAY_TASK_MIN:-0}
shard=$((SLURM_ARRAY_TASK_ID - min))
dir="$out/shard-$shard"
resume=()
if [ -d "$dir" ]; then resume=(--resume); fi
mkdir -p "$out"
exec "$umwelt" sweep "$spec" --out "$dir" --shard "$shard/$SLURM_ARRAY_TASK_COUNT" "${resume[@]}"
