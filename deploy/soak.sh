#!/usr/bin/env bash
# The soak and load test (tests/soak/soak.cc) against a release build:
#   deploy/soak.sh [SECONDS] [umwelt-soak flags…]
# Default 1800 s (the long form, on demand); deploy/run-tests.sh runs the
# short form, 60 s. 256 sessions x 4 agents, lockstep and realtime, churn,
# reconnections, watchers, recordings; prints its figures and exits 1 on
# any unexpected error, a recording that does not verify, or a leak.
# Builds umwelt-soak and umwelt-server in build/ (the release preset) if
# needed.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

seconds=${1:-1800}
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [ "$seconds" -lt 5 ] || [ "$seconds" -gt 7200 ]; then
  echo "soak.sh: SECONDS must be 5 … 7200 (got '$seconds')" >&2
  exit 2
fi
shift || true
export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=true
[ -f build/build.ninja ] || cmake --preset release >/dev/null
cmake --build build --target umwelt-soak umwelt-server
build/bin/umwelt-soak --server-bin build/bin/umwelt-server --seconds "$seconds" "$@"
