#!/usr/bin/env bash
# The step after deploy/slurm/sweep.sbatch or factorial.sbatch: joins
# OUT/shard-0 … OUT/shard-(N-1) into OUT/merged (for a factorial it then
# runs the confirmation and writes FACTORIAL.md). Submitted by submit.sh
# with --dependency=afterok on the array job.
#
#   sbatch merge.sbatch N [OUT]
#SBATCH --job-name=umwelt-merge
#SBATCH --cpus-per-task=1
#SBATCH --mem=512M
#SBATCH --time=01:00:00
#SBATCH --output=umwelt-merge-%j.log
set -euo pipefail

if [ $# -lt 1 ]; then
  echo "usage: merge.sbatch SHARDS [OUT]" >&2
  exit 2
fi
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=${SLURM_SUBMIT_DIR:-$here/../..}
umwelt=${UMWELT:-$(command -v umwelt || echo "$root/build/bin/umwelt")}
shards=$1
out=${2:-sweep-out}
dirs=()
for ((i = 0; i < shards; i++)); do dirs+=("$out/shard-$i"); done
rm -rf "$out/merged"
exec "$umwelt" merge --out "$out/merged" "${dirs[@]}"
