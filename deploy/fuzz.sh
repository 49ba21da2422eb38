#!/usr/bin/env bash
# Fuzzes the recording reader with libFuzzer for a bounded time:
#   deploy/fuzz.sh [SECONDS]     (default 30, at most 60)
# Builds only the fuzz target, with clang-14 (clang-14 and
# libclang-rt-14-dev from deploy/install-deps.sh), in build-fuzz/, and runs
# it over the seed corpus of real recordings in fuzz/corpus (new inputs go
# to build-fuzz/corpus). Exit 0 when no input crashed the reader.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

seconds=${1:-30}
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [ "$seconds" -lt 1 ] || [ "$seconds" -gt 60 ]; then
  echo "fuzz.sh: SECONDS must be 1 … 60 (got '$seconds')" >&2
  exit 2
fi
export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=true
CC=clang-14 CXX=clang++-14 cmake -S . -B build-fuzz -G Ninja \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DUMWELT_FUZZ=ON \
  -DUMWELT_BUILD_TESTS=OFF -DUMWELT_BUILD_BENCH=OFF >/dev/null
cmake --build build-fuzz -j2 --target recording_fuzz
mkdir -p build-fuzz/corpus
# -timeout: one input may take at most 10 s; -rss_limit_mb bounds memory.
build-fuzz/bin/recording_fuzz -max_total_time="$seconds" -timeout=10 \
  -rss_limit_mb=2048 -max_len=131072 -print_final_stats=1 \
  build-fuzz/corpus fuzz/corpus
