#!/usr/bin/env bash
# Runs one browser test file of `umwelt web` (tests/web/*.test.js) with
# Node's test runner, against the programs of a build:
#   tests/web/run.sh BIN_DIR ARTIFACT_DIR FILE.test.js
# Needs Debian's chromium and tests/web/node_modules (deploy/install-deps.sh
# --tests). Screenshots go to ARTIFACT_DIR (kept on failure).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
[ $# -eq 3 ] || { echo "usage: $0 BIN_DIR ARTIFACT_DIR FILE.test.js" >&2; exit 2; }
if [ ! -d "$here/node_modules/playwright-core" ]; then
  echo "run.sh: tests/web/node_modules is missing: run deploy/install-deps.sh --tests" >&2
  exit 1
fi
# The Node.js the tests need: what playwright-core's package.json asks
# for, and 18 for node --test at least.
command -v node >/dev/null 2>&1 || { echo "run.sh: node is missing: run deploy/install-deps.sh" >&2; exit 1; }
pw=$here/node_modules/playwright-core/package.json
need=$(sed -n 's/.*"node": *">= *\([0-9][0-9]*\).*/\1/p' "$pw" | head -n 1)
need=$(( ${need:-18} > 18 ? ${need:-18} : 18 ))
have=$(node -p 'process.versions.node.split(".")[0]')
if [ "$have" -lt "$need" ]; then
  echo "run.sh: the browser tests need Node.js $need or newer (playwright-core $(node -p "require('$pw').version") asks for it); this node is $(node --version)" >&2
  exit 1
fi
if [ -z "${UMWELT_CHROMIUM:-}" ] && ! command -v chromium >/dev/null 2>&1; then
  echo "run.sh: chromium is missing: run deploy/install-deps.sh --tests" >&2
  exit 1
fi
export UMWELT_BIN_DIR=$1 UMWELT_WEB_ARTIFACTS=$2
mkdir -p "$2"
cd "$here"
exec node --test --test-reporter=spec "$3"
