#!/usr/bin/env bash
# Builds deploy/Dockerfile and checks the image as a user would, then brings
# up deploy/compose.yaml (deploy/run-tests.sh runs it):
#   - starts dockerd in the background when no daemon answers (and stops it
#     at the end); exits 77, with the reason, only where it cannot start;
#   - makes debian:bookworm(-slim) with deploy/make-base-image.sh where it
#     cannot be pulled;
#   - builds the image (the host's CA bundle trusted by the build stage
#     only; the build stage's compiler cache kept across runs in
#     ~/.cache/umwelt/image-ccache, served by deploy/tools/ccache-http.py);
#   - runs it with its port published on 127.0.0.1 only: the server runs as
#     uid 10001, turns healthy, answers `umwelt server-info`, serves a
#     lockstep session to an EL and an RL agent running on this host, records
#     it into the volume (`umwelt verify` passes on the recording), and
#     `docker stop` drains it: exit 0 within the drain timeout;
#   - compose: up, the session creator, both agents and the watcher run to
#     the end of their session, the final scores are read, down -v.
#
#   deploy/container-test.sh [BUILD_DIR]     (default: build; its bin/ has the agents)
#
# Environment: UMWELT_IMAGE (default umwelt:latest), UMWELT_TEST_PORT (the
# published port; default a free one), UMWELT_BUILD_CA (a PEM bundle the
# build stage trusts; default /etc/ssl/certs/ca-certificates.crt, empty for
# none), UMWELT_CCACHE_PORT (default 39157), UMWELT_NO_COMPOSE=1.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
build=${1:-build}
bin=$(cd "$build/bin" 2>/dev/null && pwd) || { echo "container-test: no $build/bin; build first (cmake --build --preset release)" >&2; exit 1; }
image=${UMWELT_IMAGE:-umwelt:latest}
drain_timeout=20 # the image's default --drain-timeout
tag=umwelt-test-$$
skip() { echo "container-test: SKIPPED: $*" >&2; exit 77; }
die() { echo "container-test: FAILED: $*" >&2; exit 1; }
say() { printf 'container-test: %s\n' "$*"; }
for b in umwelt umwelt-el umwelt-rl; do
  [ -x "$bin/$b" ] || die "$bin/$b is missing; build it first (ninja -C $build $b)"
done

tmp=$(mktemp -d "${TMPDIR:-/tmp}/umwelt-container-test.XXXXXX")
started_dockerd=
ccache_pid=
ca_copy=
compose=()
build_pid=
cleanup() {
  set +e
  if [ -n "$build_pid" ]; then kill "$build_pid" 2>/dev/null; wait "$build_pid" 2>/dev/null; fi
  docker rm -f "$tag" >/dev/null 2>&1
  docker volume rm "$tag-rec" "$tag-k8s" >/dev/null 2>&1
  if [ ${#compose[@]} -gt 0 ]; then
    "${compose[@]}" down -v --remove-orphans >/dev/null 2>&1
  fi
  if [ -n "$ccache_pid" ]; then kill "$ccache_pid" 2>/dev/null; wait "$ccache_pid" 2>/dev/null; fi
  [ -z "$ca_copy" ] || rm -f "$ca_copy"
  if [ -n "$started_dockerd" ]; then
    say "stopping the dockerd it started (pid $started_dockerd)"
    kill "$started_dockerd" 2>/dev/null
    for _ in $(seq 1 30); do kill -0 "$started_dockerd" 2>/dev/null || break; sleep 1; done
  fi
  rm -rf "$tmp"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# The port published on 127.0.0.1: checked before anything is built.
free_port() { /usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
port=${UMWELT_TEST_PORT:-$(free_port)}
if ss -Htln "sport = :$port" 2>/dev/null | grep -q .; then
  die "port $port is in use (by $(ss -Htlnp "sport = :$port" | grep -oE 'users:\(\("[^"]+"' | cut -d'"' -f2 | head -n 1)); set UMWELT_TEST_PORT to a free port"
fi

# --- the daemon ------------------------------------------------------------
command -v docker >/dev/null 2>&1 ||
  skip "no docker command; install Debian's docker.io (deploy/install-deps.sh --tests)"
if ! docker info >/dev/null 2>"$tmp/info.err"; then
  if [ -n "${DOCKER_HOST:-}" ]; then
    skip "the Docker daemon at DOCKER_HOST=$DOCKER_HOST does not answer: $(tail -n 1 "$tmp/info.err")"
  fi
  command -v dockerd >/dev/null 2>&1 || skip "no Docker daemon answers and there is no dockerd to start (apt-get install docker.io)"
  [ "$(id -u)" -eq 0 ] || skip "no Docker daemon answers ($(tail -n 1 "$tmp/info.err")), and starting dockerd needs root: start it (sudo dockerd &), add yourself to the docker group, or run this as root"
  say "no Docker daemon answers; starting dockerd in the background (log: $tmp/dockerd.log)"
  dockerd >"$tmp/dockerd.log" 2>&1 &
  started_dockerd=$!
  for _ in $(seq 1 60); do
    docker info >/dev/null 2>&1 && break
    kill -0 "$started_dockerd" 2>/dev/null || break
    sleep 1
  done
  if ! docker info >/dev/null 2>&1; then
    tail -n 15 "$tmp/dockerd.log" >&2
    kill "$started_dockerd" 2>/dev/null
    started_dockerd=
    skip "dockerd does not start on this machine (its log above)"
  fi
fi
say "Docker $(docker version -f '{{.Server.Version}}' 2>/dev/null), storage $(docker info -f '{{.Driver}}' 2>/dev/null)"

# A daemon that answers but cannot import or run an image (seen in a chroot
# that shares the host's mount namespace: "Error processing tar file:
# remount /, flags: 0x84000: invalid argument") is a machine that cannot
# run this test, like one with no daemon.
mkdir "$tmp/probe" && echo probe >"$tmp/probe/probe.txt"
if ! tar -C "$tmp/probe" -c . | docker import - "umwelt-probe:$$" >/dev/null 2>"$tmp/probe.err"; then
  skip "the Docker daemon answers but cannot import an image: $(tail -n 1 "$tmp/probe.err")"
fi
docker rmi "umwelt-probe:$$" >/dev/null 2>&1 || true

# --- the base images -----------------------------------------------------------
deploy/make-base-image.sh || die "no base image to build from (see above)"
if ! docker run --rm debian:bookworm-slim true >/dev/null 2>"$tmp/probe.err"; then
  skip "the Docker daemon cannot run a container of the base image: $(tail -n 1 "$tmp/probe.err")"
fi

# --- the build ---------------------------------------------------------------
build_args=(--network host)
ccache_port=${UMWELT_CCACHE_PORT:-39157}
ccache_dir=${XDG_CACHE_HOME:-$HOME/.cache}/umwelt/image-ccache
if ss -Htln "sport = :$ccache_port" 2>/dev/null | grep -q .; then
  say "port $ccache_port is in use: building without the compiler cache (set UMWELT_CCACHE_PORT to another port)"
else
  mkdir -p "$ccache_dir"
  /usr/bin/python3 deploy/tools/ccache-http.py "$ccache_dir" "$ccache_port" &
  ccache_pid=$!
  for _ in $(seq 1 50); do
    (exec 3<>"/dev/tcp/127.0.0.1/$ccache_port") 2>/dev/null && break
    sleep 0.1
  done
  build_args+=(--build-arg "CCACHE_REMOTE_STORAGE=http://127.0.0.1:$ccache_port/")
fi
ca=${UMWELT_BUILD_CA-/etc/ssl/certs/ca-certificates.crt}
# Into the build context's deploy/extra-ca/ (a host.crt already there, the
# user's own, is left as it is).
if [ -n "$ca" ] && [ -f "$ca" ] && [ ! -e deploy/extra-ca/host.crt ]; then
  ca_copy=deploy/extra-ca/host.crt
  cp "$ca" "$ca_copy"
fi
say "building $image from deploy/Dockerfile (log: $tmp/build.log)"
start=$(date +%s)
# In the background, so that a signal stops it (and the test) at once.
timeout 3600 nice docker build "${build_args[@]}" -f deploy/Dockerfile -t "$image" . >"$tmp/build.log" 2>&1 &
build_pid=$!
build_rc=0
wait "$build_pid" || build_rc=$?
build_pid=
if [ "$build_rc" != 0 ]; then
  tail -n 40 "$tmp/build.log" >&2
  grep -q SELF_SIGNED_CERT_IN_CHAIN "$tmp/build.log" &&
    echo "container-test: npm does not trust this network's TLS: give its CA bundle with UMWELT_BUILD_CA=FILE (docs/operations.md)" >&2
  die "docker build failed (last lines above)"
fi
build_s=$(($(date +%s) - start))
grep -E '^(cache )?(hits|misses|Hits|Misses)|^ *(Hits|Misses|Cacheable)|Remote storage' "$tmp/build.log" | sed 's/^/  ccache: /' || true
size=$(docker image inspect -f '{{.Size}}' "$image")
say "built $image in ${build_s} s; image size $((size / 1000000)) MB"
# grep -c exits 1 when it counts none (a first build): not a failure.
cached=$(grep -c ' ---> Using cache' "$tmp/build.log" || true)
say "$cached build steps from the layer cache"

# --- the image ---------------------------------------------------------------
user=$(docker image inspect -f '{{.Config.User}}' "$image")
[ "$user" = 10001:10001 ] || die "the image runs as '$user', not 10001:10001"
docker run --rm --entrypoint /bin/sh "$image" -c '
  set -e
  for b in umwelt-server umwelt umwelt-el umwelt-rl; do "$b" --help >/dev/null; done
  if command -v g++ cc cmake npm >/dev/null; then echo "a compiler or npm in the runtime image"; exit 1; fi
  if [ -e /tmp/extra-ca ] || [ -e /tmp/extra-ca.pem ] || [ -e /src ]; then echo "build files in the runtime image"; exit 1; fi
' || die "the runtime image is not as it should be (see above)"
say "the runtime image: the four programs run, no compiler, no build files, user $user"

# --- one container, as a user runs it -----------------------------------------
docker volume create "$tag-rec" >/dev/null
if ! docker run -d --name "$tag" -p "127.0.0.1:$port:50051" \
  -v "$tag-rec:/var/lib/umwelt/recordings" "$image" >/dev/null 2>"$tmp/run.err"; then
  cat "$tmp/run.err" >&2
  grep -qiE 'address already in use|port is already allocated' "$tmp/run.err" &&
    die "port $port is in use; set UMWELT_TEST_PORT to a free port"
  die "docker run failed"
fi
published=$(docker port "$tag" 50051/tcp)
[ "$published" = "127.0.0.1:$port" ] || die "the port is published on '$published', not on 127.0.0.1:$port only"
pid=$(docker inspect -f '{{.State.Pid}}' "$tag")
uid=$(awk '/^Uid:/{print $2}' "/proc/$pid/status")
[ "$uid" = 10001 ] || die "umwelt-server runs as uid $uid, not 10001"
say "umwelt-server runs as uid $uid, published on $published only"

start=$(date +%s)
status=
for _ in $(seq 1 90); do
  status=$(docker inspect -f '{{.State.Health.Status}}' "$tag")
  [ "$status" = healthy ] && break
  [ "$(docker inspect -f '{{.State.Running}}' "$tag")" = true ] || break
  sleep 1
done
if [ "$status" != healthy ]; then
  docker logs "$tag" 2>&1 | tail -n 20 >&2
  die "the container is '$status', not healthy, after $(($(date +%s) - start)) s"
fi
say "healthy after $(($(date +%s) - start)) s"

addr=127.0.0.1:$port
timeout 10 "$bin/umwelt" --server "$addr" server-info | sed 's/^/  /' || die "umwelt server-info through $addr failed"
id=$(timeout 10 "$bin/umwelt" --server "$addr" session create --agents 2 --ticks 400 --clock lockstep --name "container test" | head -n 1)
[ -n "$id" ] || die "could not create a session through $addr"
timeout 120 "$bin/umwelt-el" --server "$addr" --session "$id" --seed 1 --name "container EL" >"$tmp/el.out" 2>&1 &
el=$!
timeout 120 "$bin/umwelt-rl" --server "$addr" --session "$id" --seed 2 --scope 4 --name "container RL" >"$tmp/rl.out" 2>&1 &
rl=$!
ok=1
wait "$el" || { ok=0; cat "$tmp/el.out" >&2; }
wait "$rl" || { ok=0; cat "$tmp/rl.out" >&2; }
[ "$ok" = 1 ] || die "the EL + RL session $id through $addr failed (output above)"
grep -hE 'food eaten|the episode is' "$tmp/el.out" "$tmp/rl.out" | sed 's/^/  /'

# The recording is in the volume; read it out through a container of the
# same image and verify it here.
found=0
for _ in $(seq 1 20); do
  docker run --rm -v "$tag-rec:/r:ro" --entrypoint /bin/sh "$image" -c 'cd /r && ls' >"$tmp/recs" 2>/dev/null || true
  if grep -q "$id" "$tmp/recs"; then found=1; break; fi
  sleep 1
done
[ "$found" = 1 ] || die "no recording of session $id in the volume (it holds: $(tr '\n' ' ' <"$tmp/recs"))"
mkdir "$tmp/rec"
docker run --rm -v "$tag-rec:/r:ro" --entrypoint tar "$image" -C /r -c . | tar -x -C "$tmp/rec"
n=0
while IFS= read -r -d '' f; do
  timeout 60 "$bin/umwelt" verify "$f" >"$tmp/verify.out" 2>&1 || { cat "$tmp/verify.out" >&2; die "umwelt verify failed on the recording ${f#"$tmp"/rec/}"; }
  n=$((n + 1))
done < <(find "$tmp/rec" -type f -name "*$id*" -print0)
[ "$n" -gt 0 ] || die "no recording file of session $id in the volume"
say "$n recording(s) of session $id in the volume; umwelt verify: identical"

start=$(date +%s)
docker stop -t $((drain_timeout + 10)) "$tag" >/dev/null
stop_s=$(($(date +%s) - start))
code=$(docker inspect -f '{{.State.ExitCode}}' "$tag")
[ "$code" = 0 ] || { docker logs "$tag" 2>&1 | tail -n 10 >&2; die "docker stop: umwelt-server exited with $code, not 0"; }
[ "$stop_s" -le "$drain_timeout" ] || die "docker stop took $stop_s s, more than the drain timeout ($drain_timeout s)"
say "docker stop: drained, exit 0 in $stop_s s (drain timeout $drain_timeout s)"
docker rm "$tag" >/dev/null

# --- the Kubernetes Jobs' commands, in this image --------------------------------
# deploy/k8s/sweep-job.yaml and sweep-merge.yaml run in the image just built
# (check-deploy.sh checks they name it): each pod's command, as the manifest
# gives it, under the pods' security context (uid 10001, read-only root file
# system, no capabilities, emptyDir /tmp and /var/lib/umwelt), on a small
# spec in 2 shards; the merge must hold every trial.
k8s_cmd() {  # MANIFEST: the container's command and args, NUL-separated
  /usr/bin/python3 - "$1" <<'PY'
import sys, yaml
for d in yaml.safe_load_all(open(sys.argv[1])):
    if d and d.get("kind") == "Job":
        c = d["spec"]["template"]["spec"]["containers"][0]
        sys.stdout.write("\0".join(c.get("command", []) + c.get("args", [])))
PY
}
mapfile -d '' shard_cmd < <(k8s_cmd deploy/k8s/sweep-job.yaml)
mapfile -d '' merge_cmd < <(k8s_cmd deploy/k8s/sweep-merge.yaml)
if [ ${#shard_cmd[@]} -eq 0 ] || [ ${#merge_cmd[@]} -eq 0 ]; then
  die "no Job command in deploy/k8s/sweep-job.yaml or sweep-merge.yaml"
fi
docker volume create "$tag-k8s" >/dev/null
pod=(docker run --rm --user 10001:10001 --read-only --cap-drop ALL --security-opt no-new-privileges
  --tmpfs /tmp --tmpfs "/var/lib/umwelt:uid=10001,gid=10001" -v "$tag-k8s:/results")
# The small spec goes where the manifests' own spec would be mounted from a
# ConfigMap; the results volume is made writable for uid 10001 (fsGroup).
docker run --rm -i -v "$tag-k8s:/results" --user 0 --entrypoint /bin/sh "$image" \
  -c 'cat > /results/spec.txtpb && chown 10001:10001 /results' <<'SPEC' || die "could not prepare the Jobs' volume"
name: "k8s test"
repetitions: 2
base_seed: 3
ticks: 200
arms { agent: AGENT_KIND_RL label: "rl" scope { values: [2, 8] } }
arms { agent: AGENT_KIND_EL label: "el" depth { values: [3] } }
SPEC
for k in 0 1; do
  timeout 300 "${pod[@]}" -e SPEC=/results/spec.txtpb -e SHARDS=2 -e JOB_COMPLETION_INDEX=$k \
    --entrypoint "${shard_cmd[0]}" "$image" "${shard_cmd[@]:1}" >"$tmp/k8s-$k.log" 2>&1 ||
    { tail -n 20 "$tmp/k8s-$k.log" >&2; die "deploy/k8s/sweep-job.yaml: pod $k's command failed in $image"; }
done
timeout 120 "${pod[@]}" -e SHARDS=2 --entrypoint "${merge_cmd[0]}" "$image" "${merge_cmd[@]:1}" >"$tmp/k8s-merge.log" 2>&1 ||
  { tail -n 20 "$tmp/k8s-merge.log" >&2; die "deploy/k8s/sweep-merge.yaml: the merge command failed in $image"; }
rows=$(docker run --rm -v "$tag-k8s:/results:ro" --entrypoint /bin/sh "$image" -c 'tail -n +2 /results/merged/trials.csv | wc -l')
[ "$rows" = 6 ] || die "the Kubernetes Jobs' merge holds $rows trials, not 6"
docker volume rm "$tag-k8s" >/dev/null
say "deploy/k8s Jobs' commands in $image: 2 shards and the merge, 6 trials, as uid 10001 on a read-only root"

# --- compose -----------------------------------------------------------------
if [ "${UMWELT_NO_COMPOSE:-}" = 1 ]; then
  say "compose skipped (UMWELT_NO_COMPOSE=1)"
  exit 0
fi
if docker compose version >/dev/null 2>&1; then
  compose=(docker compose)
elif command -v docker-compose >/dev/null 2>&1; then
  compose=(docker-compose)
else
  die "neither 'docker compose' nor docker-compose is installed (apt-get install docker-compose, or deploy/install-deps.sh --tests)"
fi
cport=${UMWELT_TEST_PORT:-$(free_port)}
export UMWELT_PORT=$cport UMWELT_IMAGE=$image
compose+=(-p "$tag" -f deploy/compose.yaml)
say "compose: ${compose[*]} up (server on 127.0.0.1:$cport)"
timeout 120 "${compose[@]}" up -d --no-build >"$tmp/compose.log" 2>&1 || {
  cat "$tmp/compose.log" >&2
  die "compose up failed"
}
# The agents and the watcher end with their session.
for svc in session el rl watcher; do
  cid=$("${compose[@]}" ps -q "$svc")
  [ -n "$cid" ] || { "${compose[@]}" ps >&2; die "compose: no $svc container"; }
  code=$(timeout 300 docker wait "$cid") || die "compose: $svc did not end within 300 s"
  [ "$code" = 0 ] || { "${compose[@]}" logs "$svc" | tail -n 20 >&2; die "compose: $svc exited with $code"; }
done
sid=$("${compose[@]}" ps -q server)
[ "$(docker inspect -f '{{.State.Health.Status}}' "$sid")" = healthy ] || die "compose: the server is not healthy"
[ "$(docker port "$sid" 50051/tcp)" = "127.0.0.1:$cport" ] || die "compose: the server is not published on 127.0.0.1:$cport only"
"${compose[@]}" logs --no-color el rl >"$tmp/compose-agents.log" 2>&1
grep -E 'food eaten|the episode is' "$tmp/compose-agents.log" | sed 's/^/  /'
[ "$(grep -c 'food eaten' "$tmp/compose-agents.log")" = 2 ] || die "compose: the agents did not print their final scores"
ticks=$("${compose[@]}" logs --no-color watcher 2>&1 | grep -c 'tick' || true)
[ "$ticks" -gt 0 ] || die "compose: the watcher printed no tick"
say "compose: session, EL, RL and watcher (${ticks} lines) ran to the end; down -v"
"${compose[@]}" down -v --remove-orphans >/dev/null 2>&1 || die "compose down -v failed"
compose=()
say "passed"
