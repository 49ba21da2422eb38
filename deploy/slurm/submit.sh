#!/usr/bin/env bash
# Submits a sharded sweep to Slurm: an array job of N tasks
# (sweep.sbatch), then the merge (merge.sbatch) once every task succeeded.
#
#   deploy/slurm/submit.sh [-n N] [SPEC [OUT]]
#
# N defaults to 4. Prints the two job ids.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
shards=4
if [ "${1:-}" = "-n" ]; then
  shards=${2:?"-n needs a number"}
  shift 2
fi
case "$shards" in
  '' | *[!0-9]* | 0) echo "submit.sh: -n must be a whole number of at least 1, not '$shards'" >&2; exit 2 ;;
esac
spec=${1:-}
out=${2:-sweep-out}
args=()
if [ -n "$spec" ]; then args=("$spec" "$out"); fi
array=$(sbatch --parsable --array="0-$((shards - 1))" "$here/sweep.sbatch" "${args[@]}")
merge=$(sbatch --parsable --dependency="afterok:$array" "$here/merge.sbatch" "$shards" "$out")
echo "sweep array job $array ($shards tasks), merge job $merge; results in $out/merged"
