#!/usr/bin/env bash
# Installs everything Umwelt's build, tests and tools need on Debian 12.
# Idempotent: packages already present are left alone; safe to run again.
# Used by the README, by .ci/run and by deploy/Dockerfile.
#
#   deploy/install-deps.sh            what the build and the tools need
#   deploy/install-deps.sh --tests    that, and what only the tests need
#                                     (deploy/run-tests.sh)
#   deploy/install-deps.sh --runtime  only the shared libraries the binaries need
set -euo pipefail

mode=full
case "${1:-}" in
  "") ;;
  --tests) mode=tests ;;
  --runtime) mode=runtime ;;
  *) echo "install-deps.sh: unknown option '$1' (expected --tests, --runtime or nothing)" >&2; exit 2 ;;
esac

if [ "$(id -u)" -eq 0 ]; then
  SUDO=()
elif command -v sudo >/dev/null 2>&1; then
  SUDO=(sudo)
else
  echo "install-deps.sh: run as root or install sudo" >&2
  exit 1
fi

runtime_pkgs=(libgrpc++1.51 libprotobuf32 libspdlog1.10 libcpp-httplib0.11 ca-certificates)
build_pkgs=(
  build-essential cmake ninja-build ccache pkg-config git
  libgrpc++-dev libgrpc-dev libprotobuf-dev protobuf-compiler protobuf-compiler-grpc
  libabsl-dev libspdlog-dev libcli11-dev libfmt-dev libgtest-dev libgmock-dev libbenchmark-dev
  libcpp-httplib-dev
  clang-14 clang-format-14 libclang-rt-14-dev
  python3 python3-grpcio python3-protobuf
  # The Python package (client/python): pip installs it offline into a venv
  # that sees these (python3 -m venv --system-site-packages).
  python3-numpy python3-venv python3-pip python3-setuptools python3-wheel
  gnuplot-nox openssl
  shellcheck yamllint python3-yaml iproute2
)
# Only the tests need these: the web viewer's tests drive Debian's chromium;
# deploy/container-test.sh builds and runs the image with Debian's Docker
# and compose (and debootstrap where the base image cannot be pulled);
# deploy/slurm-test.sh runs a one-node Slurm cluster (slurm-wlm, munge);
# check-deploy.sh reads the Kubernetes manifests with kubectl; the
# sanitizer builds name frames, and match deploy/tsan.supp and lsan.supp,
# only through llvm-symbolizer (llvm-14); the Python package's tests run
# under pytest.
test_pkgs=(chromium docker.io docker-compose debootstrap slurm-wlm munge llvm-14 python3-pytest)
# kubectl may come from elsewhere (a cloud SDK's package); Debian's would conflict.
if ! command -v kubectl >/dev/null 2>&1; then test_pkgs+=(kubernetes-client); fi
# Node.js may come from elsewhere with npm inside it; Debian's npm would conflict.
if ! command -v npm >/dev/null 2>&1; then build_pkgs+=(nodejs npm); fi
case "$mode" in
  runtime) pkgs=("${runtime_pkgs[@]}") ;;
  full) pkgs=("${runtime_pkgs[@]}" "${build_pkgs[@]}") ;;
  tests) pkgs=("${runtime_pkgs[@]}" "${build_pkgs[@]}" "${test_pkgs[@]}") ;;
esac

missing=()
for p in "${pkgs[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -gt 0 ]; then
  echo "install-deps.sh: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  "${SUDO[@]}" apt-get update -qq
  "${SUDO[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "install-deps.sh: Debian packages already installed"
fi

if [ "$mode" != runtime ]; then
  # buf lints the protos; it ships as an npm package with its binary inside.
  # The version is pinned by deploy/tools/package-lock.json.
  tools=$(cd "$(dirname "${BASH_SOURCE[0]}")/tools" && pwd)
  if [ ! -x "$tools/node_modules/.bin/buf" ]; then
    echo "install-deps.sh: installing buf into $tools/node_modules"
    (cd "$tools" && npm ci --no-audit --no-fund --loglevel=error)
  fi
  # The Node example agent's gRPC libraries, pinned by agents/node/package-lock.json.
  node_agent=$(cd "$(dirname "${BASH_SOURCE[0]}")/../agents/node" && pwd)
  if [ ! -d "$node_agent/node_modules/@grpc/grpc-js" ] || [ ! -d "$node_agent/node_modules/@grpc/proto-loader" ]; then
    echo "install-deps.sh: installing the Node agent's packages into $node_agent/node_modules"
    (cd "$node_agent" && npm ci --no-audit --no-fund --loglevel=error)
  fi
  # The web viewer's chart library (uPlot), embedded into `umwelt` at build
  # time; pinned by tools/web/package-lock.json.
  web_page=$(cd "$(dirname "${BASH_SOURCE[0]}")/../tools/web" && pwd)
  if [ ! -f "$web_page/node_modules/uplot/dist/uPlot.iife.min.js" ]; then
    echo "install-deps.sh: installing the web viewer's chart library into $web_page/node_modules"
    (cd "$web_page" && npm ci --no-audit --no-fund --loglevel=error)
  fi
fi
if [ "$mode" = tests ]; then
  # The browser tests' playwright-core and gRPC client, pinned by
  # tests/web/package-lock.json (Chromium itself is Debian's).
  web_tests=$(cd "$(dirname "${BASH_SOURCE[0]}")/../tests/web" && pwd)
  if [ ! -d "$web_tests/node_modules/playwright-core" ] || [ ! -d "$web_tests/node_modules/@grpc/grpc-js" ]; then
    echo "install-deps.sh: installing the browser tests' packages into $web_tests/node_modules"
    (cd "$web_tests" && npm ci --no-audit --no-fund --loglevel=error)
  fi
fi
echo "install-deps.sh: done"
