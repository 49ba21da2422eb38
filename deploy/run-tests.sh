#!/usr/bin/env bash
# Runs every check and test of Umwelt, as CI does:
#   1. formatting (clang-format, Google style) of all C++ sources, and the
#      layering of their includes (deploy/check-layers.sh);
#   2. buf lint (STANDARD rules) of the protos;
#   3. shellcheck of every shell script, yamllint of the compose file and
#      the Kubernetes manifests;
#   4. the release build (warnings as errors) and every test under CTest;
#   5. deploy/check-deploy.sh: the Dockerfile and the README use the same
#      installer, and the container, compose, Kubernetes and Slurm files fit
#      the binaries just built (kubectl reads the manifests offline); then
#      deploy/container-test.sh builds the image and runs it, its Kubernetes
#      Jobs' commands and compose, and deploy/slurm-test.sh runs the Slurm
#      scripts on a one-node cluster (each skipped, exit 77, with the reason,
#      where the machine cannot run a Docker daemon or a cluster);
#   6. the soak test's short form, 60 s of 256 sessions x 4 agents
#      (tests/soak; --no-soak skips it; deploy/soak.sh runs the 30 min form
#      on demand);
#   7. every parser of outside input under libFuzzer, 30 s each
#      (deploy/fuzz.sh);
#   8. the concurrency-heavy tests (server, recorder, faults, the sweep
#      runner) in a ThreadSanitizer build (the tsan preset; --no-tsan skips
#      them): about 5 min to build from nothing, 1 min of tests;
#   9. the unit and integration tests again in an ASan/UBSan build.
# Run deploy/install-deps.sh --tests first on a new machine.
#   deploy/run-tests.sh [--no-asan] [--no-tsan] [--no-soak]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

asan=1
tsan=1
soak=1
for arg in "$@"; do
  case "$arg" in
    --no-asan) asan=0 ;;
    --no-tsan) tsan=0 ;;
    --no-soak) soak=0 ;;
    *) echo "run-tests.sh: unknown option '$arg' (expected --no-asan, --no-tsan, --no-soak)" >&2; exit 2 ;;
  esac
done

# Each step's name as it starts; at the end, how long each took.
steps=()
last=$SECONDS
step() {
  [ ${#steps[@]} -eq 0 ] || steps[-1]+=" $((SECONDS - last))"
  last=$SECONDS
  steps+=("$1")
  printf '\n== %s\n' "$*"
}
timings() {
  [ ${#steps[@]} -eq 0 ] || steps[-1]+=" $((SECONDS - last))"
  printf '\n== all checks and tests passed in %d s:\n' "$SECONDS"
  for s in "${steps[@]}"; do printf '%6s s  %s\n' "${s##* }" "${s% *}"; done
}

# ccache hits across clones in other folders (CI builds a fresh clone),
# and room for the four builds (release, ASan, TSan, fuzzers), whose
# precompiled headers alone are about 300 MB each before compression.
export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=true
export CCACHE_MAXSIZE="${CCACHE_MAXSIZE:-12G}"

# The sanitizers name the frames of a report, and match deploy/tsan.supp
# and lsan.supp, only through LLVM's symbolizer: without it every
# suppressed race is reported as <null> frames. Checked before an hour of
# work, not after.
symbolizer=/usr/lib/llvm-14/bin/llvm-symbolizer
require_symbolizer() {
  if [ ! -x "$symbolizer" ]; then
    echo "run-tests.sh: $symbolizer is missing; the sanitizer steps cannot name what they report or suppress." >&2
    echo "run-tests.sh: install Debian's llvm-14 (deploy/install-deps.sh --tests), or skip them: --no-tsan --no-asan" >&2
    exit 1
  fi
}

step "the tools the tests use"
version() {  # NAME COMMAND...: the first line with a version number it prints, or "not installed"
  local name=$1; shift
  local v
  v=$("$@" 2>/dev/null | grep -m 1 -E '[0-9]+\.[0-9]+') || true
  printf '  %-16s %s\n' "$name" "${v:-not installed}"
}
version cmake cmake --version
version g++ g++ --version
version clang++-14 clang++-14 --version
version llvm-symbolizer "$symbolizer" --version
version node node --version
version playwright-core node -p "require('./tests/web/node_modules/playwright-core/package.json').version"
version chromium chromium --version
version docker docker --version
version slurm env PATH="$PATH:/usr/sbin" slurmctld -V
version python3 /usr/bin/python3 --version
version pytest /usr/bin/python3 -m pytest --version
if [ "$tsan" = 1 ] || [ "$asan" = 1 ]; then require_symbolizer; fi

step "clang-format (Google style)"
mapfile -t sources < <(git ls-files -- '*.cc' '*.h')
clang_format=$(command -v clang-format-14 || command -v clang-format)
"$clang_format" --dry-run -Werror "${sources[@]}"
echo "${#sources[@]} files formatted"

step "include layers"
deploy/check-layers.sh

step "buf lint"
(cd proto && ../deploy/tools/node_modules/.bin/buf lint)
echo "protos lint clean"

step "shellcheck"
# Every script in the repository: *.sh, *.sbatch, and files with a shell #!.
mapfile -t scripts < <({
  git ls-files -- '*.sh' '*.sbatch'
  git ls-files -z | while IFS= read -r -d '' f; do
    [ -f "$f" ] && head -n 1 "$f" | grep -qE '^#!.*/(env )?(ba|da)?sh' && echo "$f"
  done
} | sort -u)
shellcheck "${scripts[@]}"
echo "${#scripts[@]} scripts clean"

step "yamllint"
yamllint -s deploy/compose.yaml deploy/k8s/
echo "compose file and Kubernetes manifests clean"

step "release build"
cmake --preset release >/dev/null
cmake --build --preset release

step "tests (release)"
ctest --preset release

step "deploy files"
deploy/check-deploy.sh build

# Exit 77: skipped, with the reason printed (no Docker daemon can start,
# no root for a Slurm cluster); anything else non-zero fails the run.
skippable() {
  local rc=0
  "$@" || rc=$?
  if [ "$rc" = 77 ]; then
    echo "(skipped: $1, reason above)"
  elif [ "$rc" != 0 ]; then
    exit "$rc"
  fi
}

step "the image, its Kubernetes Jobs and compose (deploy/container-test.sh)"
skippable deploy/container-test.sh build

step "the Slurm scripts on a one-node cluster (deploy/slurm-test.sh)"
skippable deploy/slurm-test.sh build

if [ "$soak" = 1 ]; then
  step "soak, short form (60 s)"
  build/bin/umwelt-soak --server-bin build/bin/umwelt-server --seconds 60
fi

step "fuzz every parser of outside input (30 s each)"
deploy/fuzz.sh 30

if [ "$tsan" = 1 ]; then
  require_symbolizer
  step "ThreadSanitizer build (the concurrency-heavy tests)"
  cmake --preset tsan >/dev/null
  cmake --build --preset tsan --target server_test record_test fault_test experiments_test
  step "tests (ThreadSanitizer)"
  ctest --preset tsan -R '^(Session|Server|Record|StreamRecording|DiskFull|fault\.|experiments\.)'
fi

if [ "$asan" = 1 ]; then
  require_symbolizer
  step "ASan/UBSan build"
  cmake --preset asan >/dev/null
  cmake --build --preset asan
  step "tests (ASan/UBSan)"
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:external_symbolizer_path=$symbolizer \
    UBSAN_OPTIONS=print_stacktrace=1:external_symbolizer_path=$symbolizer \
    LSAN_OPTIONS="suppressions=$PWD/deploy/lsan.supp" ctest --preset asan
fi

timings
