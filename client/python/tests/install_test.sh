#!/usr/bin/env bash
# The install a user makes, offline: a venv that sees Debian's packages
# (python3 -m venv --system-site-packages), then `pip install
# --no-build-isolation --no-index` of a copy of the clone's client/python
# (with proto/ and the top CMakeLists.txt beside it, as in a clone), then an
# episode of the default env on its embedded server, umwelt-server found on
# PATH, from another directory. Checks that the stubs were generated into
# the venv and not into the sources.
#
#   install_test.sh --python PYTHON --server-bin UMWELT_SERVER --work DIR
#
# DIR is emptied first. Prints what it checked; exits 1 naming what failed.
set -euo pipefail

usage() { echo "usage: install_test.sh --python PYTHON --server-bin SERVER --work DIR" >&2; exit 2; }
python="" server_bin="" work=""
while [ $# -gt 0 ]; do
  case "$1" in
    --python) python=$2; shift 2 ;;
    --server-bin) server_bin=$2; shift 2 ;;
    --work) work=$2; shift 2 ;;
    *) usage ;;
  esac
done
if [ -z "$python" ] || [ -z "$server_bin" ] || [ -z "$work" ]; then usage; fi
server_bin=$(realpath "$server_bin")
fail() { echo "FAIL: $*" >&2; exit 1; }
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source_root=$(cd "$here/../../.." && pwd)

"$python" -c 'import venv, ensurepip' 2>/dev/null ||
  fail "$python has no venv module: install Debian's python3-venv (deploy/install-deps.sh)"

rm -rf "$work"
mkdir -p "$work/clone/client/python" "$work/elsewhere"
cp -r "$source_root/proto" "$source_root/CMakeLists.txt" "$work/clone/"
(cd "$source_root/client/python" &&
  tar --exclude=./build --exclude='./*.egg-info' --exclude=__pycache__ -cf - .) |
  (cd "$work/clone/client/python" && tar -xf -)

timeout 120 "$python" -m venv --system-site-packages "$work/venv"
timeout 180 "$work/venv/bin/pip" install --no-build-isolation --no-index \
  --disable-pip-version-check --quiet "$work/clone/client/python" ||
  fail "pip install --no-build-isolation --no-index failed (see above)"
echo "ok: pip install --no-build-isolation --no-index into a --system-site-packages venv"

package=$("$work/venv/bin/python" -c 'import os, umwelt; print(os.path.dirname(umwelt.__file__))')
case "$package" in
  "$work/venv/"*) ;;
  *) fail "umwelt was imported from $package, not from the venv" ;;
esac
for stub in umwelt_pb2_grpc.py recording_pb2.py; do
  [ -f "$package/v1/$stub" ] || fail "the generated stubs are not in $package/v1 ($stub)"
done
if find "$work/clone/client/python/umwelt" -name '*_pb2*.py' | grep -q .; then
  fail "stubs were generated into the sources"
fi
echo "ok: the stubs were generated into $package/v1"

cd "$work/elsewhere"
PATH="$(dirname "$server_bin"):$PATH" timeout 60 "$work/venv/bin/python" - <<'EOF'
import grpc, numpy, umwelt
from umwelt.envs import UmweltEnv

env = UmweltEnv(ticks=20)
obs, info = env.reset(seed=1)
assert obs in env.observation_space, obs
for tick in range(20):
    obs, reward, terminated, truncated, info = env.step(tick % 3)
assert truncated and not terminated and info["tick"] == 19, info
env.close()
print(f"ok: umwelt {umwelt.__version__} played 20 ticks on an embedded umwelt-server "
      f"(grpcio {grpc.__version__}, numpy {numpy.__version__})")
EOF
