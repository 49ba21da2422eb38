#!/usr/bin/env bash
# Fuzzes every parser of outside input with libFuzzer, each for a bounded
# time:
#   deploy/fuzz.sh [SECONDS] [TARGET…]   (default 30 s each, at most 60;
#                                         default every target)
# Targets (fuzz/CMakeLists.txt) and their seed corpora in the repository:
#   recording_fuzz          fuzz/corpus              recording files
#   maze_fuzz               fuzz/corpus-maze         maze text
#   config_fuzz             fuzz/corpus-config       session configs (text, JSON)
#   sweep_spec_fuzz         fuzz/corpus-sweep        sweep specs
#   experiment_stream_fuzz  fuzz/corpus-experiments  ExperimentStream requests
# Builds only the fuzz targets, with clang-14 (clang-14 and
# libclang-rt-14-dev from deploy/install-deps.sh), in build-fuzz/. Each
# target first runs every input of fuzz/regressions/TARGET (inputs that
# once crashed it), then fuzzes its corpus; new inputs go to
# build-fuzz/corpus/TARGET. Prints inputs per second for each. Exit 0 when
# no input crashed any target.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

seconds=${1:-30}
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [ "$seconds" -lt 1 ] || [ "$seconds" -gt 60 ]; then
  echo "fuzz.sh: SECONDS must be 1 … 60 (got '$seconds')" >&2
  exit 2
fi
shift || true
all=(recording_fuzz maze_fuzz config_fuzz sweep_spec_fuzz experiment_stream_fuzz)
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=("${all[@]}")

corpus_of() {
  case "$1" in
    recording_fuzz) echo fuzz/corpus ;;
    maze_fuzz) echo fuzz/corpus-maze ;;
    config_fuzz) echo fuzz/corpus-config ;;
    sweep_spec_fuzz) echo fuzz/corpus-sweep ;;
    experiment_stream_fuzz) echo fuzz/corpus-experiments ;;
    *) echo "fuzz.sh: unknown target '$1' (expected one of ${all[*]})" >&2; exit 2 ;;
  esac
}
# What one input may be: the size of the largest seed, with room to grow.
max_len_of() {
  case "$1" in
    recording_fuzz) echo 32768 ;;
    *) echo 8192 ;;
  esac
}
for t in "${targets[@]}"; do corpus_of "$t" >/dev/null; done

export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=true
CC=clang-14 CXX=clang++-14 cmake -S . -B build-fuzz -G Ninja \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DUMWELT_FUZZ=ON \
  -DUMWELT_BUILD_TESTS=OFF -DUMWELT_BUILD_BENCH=OFF >/dev/null
cmake --build build-fuzz -j2 --target "${targets[@]}"

summary=()
for t in "${targets[@]}"; do
  corpus=$(corpus_of "$t")
  printf '\n== %s (%s s over %s)\n' "$t" "$seconds" "$corpus"
  if [ -d "fuzz/regressions/$t" ] && [ -n "$(ls -A "fuzz/regressions/$t")" ]; then
    build-fuzz/bin/"$t" fuzz/regressions/"$t"/*
  fi
  mkdir -p build-fuzz/corpus/"$t"
  log=build-fuzz/"$t".log
  # -timeout: one input may take at most 10 s; -rss_limit_mb bounds memory.
  if ! build-fuzz/bin/"$t" -max_total_time="$seconds" -timeout=10 \
      -rss_limit_mb=2048 -max_len="$(max_len_of "$t")" -print_final_stats=1 \
      -artifact_prefix=build-fuzz/"$t"- \
      build-fuzz/corpus/"$t" "$corpus" >"$log" 2>&1; then
    tail -n 60 "$log"
    echo "fuzz.sh: $t crashed; the input is in build-fuzz/$t-*" >&2
    exit 1
  fi
  grep -E '^#[0-9]+.*DONE|stat::' "$log" || true
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
  time=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log")
  summary+=("$(printf '%-24s %10s inputs  %8s per second' "$t" "$runs" "$time")")
done
printf '\n== fuzzing summary (%s s each)\n' "$seconds"
printf '%s\n' "${summary[@]}"
