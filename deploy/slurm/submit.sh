#!/usr/bin/env bash
# Submits a sharded sweep to Slurm: an array job of N tasks
# (sweep.sbatch), then the merge (merge.sbatch) once every task succeeded.
# With --factorial, `umwelt reproduce --factorial` instead (factorial.sbatch;
# the merge then also runs the confirmation and writes FACTORIAL.md).
#
#   deploy/slurm/submit.sh [-n N] [SPEC [OUT]]
#   deploy/slurm/submit.sh --factorial [-n N] [OUT [REPS]]
#
# N defaults to 4. Prints the two job ids.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
shards=4
task=sweep.sbatch
default_out=sweep-out
if [ "${1:-}" = "--factorial" ]; then
  task=factorial.sbatch
  default_out=factorial-out
  shift
fi
if [ "${1:-}" = "-n" ]; then
  shards=${2:?"-n needs a number"}
  shift 2
fi
case "$shards" in
  '' | *[!0-9]* | 0) echo "submit.sh: -n must be a whole number of at least 1, not '$shards'" >&2; exit 2 ;;
esac
if [ "$task" = factorial.sbatch ]; then
  out=${1:-$default_out}
  args=("$out" "${2:-15}")
else
  spec=${1:-}
  out=${2:-$default_out}
  args=()
  if [ -n "$spec" ]; then args=("$spec" "$out"); fi
fi
array=$(sbatch --parsable --array="0-$((shards - 1))" "$here/$task" "${args[@]}")
merge=$(sbatch --parsable --dependency="afterok:$array" "$here/merge.sbatch" "$shards" "$out")
echo "${task%.sbatch} array job $array ($shards tasks), merge job $merge; results in $out/merged"
