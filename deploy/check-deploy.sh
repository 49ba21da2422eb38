#!/usr/bin/env bash
# Checks of deploy/ that need no Docker daemon or cluster (CI runs them;
# the image itself cannot be built there):
#   - the Dockerfile and the README install with the same installer,
#     deploy/install-deps.sh (full in the build stage, --runtime in the
#     runtime stage, the README's commands verbatim);
#   - the Dockerfile's stages are Debian 12 (bookworm) images, every COPY
#     source exists, the runtime stage runs as a non-root user and has a
#     HEALTHCHECK;
#   - every flag the compose file, the Kubernetes manifests and the Slurm
#     scripts pass to a binary is one the binary accepts (its --help), and
#     the sweep spec they use by default exists;
#   - the shared libraries of the built binaries all come from the Debian
#     packages that `install-deps.sh --runtime` installs (or their
#     dependencies), so the slim image can run them.
#
#   deploy/check-deploy.sh [BUILD_DIR]    (default: build)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
build=${1:-build}
failures=0
fail() { echo "check-deploy: $*" >&2; failures=$((failures + 1)); }

dockerfile=deploy/Dockerfile
installer=deploy/install-deps.sh

# --- one installer ----------------------------------------------------------
grep -qE '^(RUN| +&&) deploy/install-deps\.sh( |$)' "$dockerfile" ||
  fail "$dockerfile: the build stage does not RUN $installer"
grep -qE '^RUN /tmp/install-deps\.sh --runtime' "$dockerfile" ||
  fail "$dockerfile: the runtime stage does not RUN install-deps.sh --runtime"
grep -qE '^COPY deploy/install-deps\.sh ' "$dockerfile" ||
  fail "$dockerfile: does not COPY $installer into the image"
if grep -nE 'apt-get (install|update)|apt install' "$dockerfile"; then
  fail "$dockerfile: installs packages itself instead of through $installer"
fi
grep -q "deploy/install-deps.sh && cmake --preset release" README.md ||
  fail "README.md: the main-job command does not start with deploy/install-deps.sh"
grep -q "deploy/install-deps.sh --tests && deploy/run-tests.sh" README.md ||
  fail "README.md: the test command does not start with deploy/install-deps.sh"
grep -q "deploy/install-deps.sh --tests && deploy/run-tests.sh" .ci/run ||
  fail ".ci/run: does not run deploy/install-deps.sh --tests && deploy/run-tests.sh"

# --- the Dockerfile ---------------------------------------------------------
while read -r image; do
  case "$image" in
    debian:bookworm | debian:bookworm-slim | debian:bookworm-*) ;;
    *) fail "$dockerfile: stage image '$image' is not Debian 12 (debian:bookworm…)" ;;
  esac
done < <(sed -nE 's/^FROM ([^ ]+).*/\1/p' "$dockerfile")
while read -r sources; do
  for src in $sources; do
    [ -e "$src" ] || fail "$dockerfile: COPY source '$src' does not exist"
  done
done < <(grep -E '^COPY ' "$dockerfile" | grep -v -- '--from=' |
  sed -E 's/^COPY //; s/ [^ ]+$//')
runtime=$(awk '/^FROM /{stage=$0} {if (stage ~ /AS runtime/) print}' "$dockerfile")
user=$(sed -nE 's/^USER ([^ ]+).*/\1/p' <<<"$runtime" | tail -1)
case "$user" in
  "" | root | 0 | 0:*) fail "$dockerfile: the runtime stage runs as '${user:-root}', not a user of its own" ;;
esac
grep -q '^HEALTHCHECK ' <<<"$runtime" || fail "$dockerfile: the runtime stage has no HEALTHCHECK"

# --- flags in the manifests -------------------------------------------------
# The flags used after a binary's name (or in an args list of a container
# whose entrypoint is it), checked against its --help.
check_flags() {  # BINARY_PATH NAME FILE FLAG...
  local bin=$1 name=$2 file=$3
  shift 3
  [ -x "$bin" ] || return 0
  local help
  help=$(
    "$bin" --help 2>&1
    if [ "$name" = umwelt ]; then
      for sub in sweep merge watch health session reproduce; do "$bin" "$sub" --help 2>/dev/null || true; done
      "$bin" session create --help 2>/dev/null || true
    fi
  )
  for flag in "$@"; do
    grep -qE -- "(^|[ ,])${flag}([ =,]|$)" <<<"$help" || fail "$file: $name has no flag $flag"
  done
}
flags_after() {  # WORD FILE: the --flags on lines that mention WORD
  grep -E -- "$1" "$2" | grep -oE -- '--[a-z][a-z0-9-]+' | sort -u || true
}
server_flags() {  # FILE: the args of umwelt-server (compose command, k8s args)
  /usr/bin/python3 - "$1" <<'PY'
import sys, yaml
flags = set()
for doc in yaml.safe_load_all(open(sys.argv[1])):
    if not isinstance(doc, dict):
        continue
    for svc in (doc.get("services") or {}).values():
        if "entrypoint" not in svc and isinstance(svc.get("command"), list):
            flags.update(a.split("=")[0] for a in svc["command"] if a.startswith("--"))
    spec = (doc.get("spec") or {}).get("template", {}).get("spec", {})
    for c in spec.get("containers", []):
        if "command" not in c:
            flags.update(a.split("=")[0] for a in c.get("args", []) if a.startswith("--"))
print("\n".join(sorted(flags)))
PY
}
server_bin=$build/bin/umwelt-server
cli_bin=$build/bin/umwelt
for file in deploy/compose.yaml deploy/k8s/*.yaml; do
  mapfile -t sflags < <(server_flags "$file")
  [ ${#sflags[@]} -eq 0 ] || check_flags "$server_bin" umwelt-server "$file" "${sflags[@]}"
  mapfile -t cflags < <(flags_after 'umwelt (--server|sweep|merge|watch|session|reproduce)' "$file")
  [ ${#cflags[@]} -eq 0 ] || check_flags "$cli_bin" umwelt "$file" "${cflags[@]}"
  for agent in el rl; do
    mapfile -t aflags < <(flags_after "umwelt-$agent " "$file")
    [ ${#aflags[@]} -eq 0 ] || check_flags "$build/bin/umwelt-$agent" "umwelt-$agent" "$file" "${aflags[@]}"
  done
done
mapfile -t dflags < <(sed -nE 's/^CMD \[(.*)\]$/\1/p' "$dockerfile" | tr ',' '\n' |
  sed -E 's/^ *"//; s/"$//' | grep -E '^--' | sed 's/=.*//' | sort -u)
[ ${#dflags[@]} -eq 0 ] || check_flags "$server_bin" umwelt-server "$dockerfile CMD" "${dflags[@]}"
mapfile -t hflags < <(grep -E '^ *CMD \["umwelt"' "$dockerfile" | grep -oE -- '--[a-z][a-z0-9-]+' | sort -u)
[ ${#hflags[@]} -eq 0 ] || check_flags "$cli_bin" umwelt "$dockerfile HEALTHCHECK" "${hflags[@]}"
for file in deploy/slurm/*.sbatch; do
  # shellcheck disable=SC2016 # the literal text $umwelt of the scripts
  mapfile -t cflags < <(flags_after '"\$umwelt" (sweep|merge|reproduce)' "$file")
  [ ${#cflags[@]} -eq 0 ] || check_flags "$cli_bin" umwelt "$file" "${cflags[@]}"
done
while read -r spec; do
  local_spec=deploy/sweeps/${spec#/usr/local/share/umwelt/sweeps/}
  [ -f "$local_spec" ] || fail "a manifest uses $spec, but $local_spec does not exist"
done < <(grep -rhoE '/usr/local/share/umwelt/sweeps/[A-Za-z0-9._-]+' deploy/k8s deploy/slurm deploy/compose.yaml | sort -u)

# --- the Kubernetes manifests, as a cluster would read them ------------------
# (no API server here): every object named; ConfigMap keys, claims and
# volumes that are referred to exist; the server has gRPC probes on its
# port; the sweep Job is Indexed and its SHARDS agree with completions.
if ! /usr/bin/python3 - deploy/k8s/*.yaml <<'PY'
import sys, yaml
docs, problems = [], []
for path in sys.argv[1:]:
    for d in yaml.safe_load_all(open(path)):
        if d:
            docs.append((path, d))
def by_kind(kind):
    return {d["metadata"]["name"]: d for _, d in docs if d.get("kind") == kind}
for path, d in docs:
    for key in ("apiVersion", "kind"):
        if key not in d:
            problems.append(f"{path}: an object without {key}")
    if not d.get("metadata", {}).get("name"):
        problems.append(f"{path}: a {d.get('kind')} without metadata.name")
configmaps, claims = by_kind("ConfigMap"), by_kind("PersistentVolumeClaim")
for path, d in docs:
    if d.get("kind") not in ("Deployment", "Job"):
        continue
    name = f"{path}: {d['kind']} {d['metadata']['name']}"
    pod = d["spec"]["template"]["spec"]
    volumes = {v["name"]: v for v in pod.get("volumes", [])}
    for v in volumes.values():
        claim = v.get("persistentVolumeClaim", {}).get("claimName")
        if claim and claim not in claims:
            problems.append(f"{name}: volume {v['name']} uses claim {claim}, defined nowhere")
    sel = d["spec"].get("selector", {}).get("matchLabels", {})
    labels = d["spec"]["template"].get("metadata", {}).get("labels", {})
    if any(labels.get(k) != v for k, v in sel.items()):
        problems.append(f"{name}: the selector does not match the pod's labels")
    if pod.get("securityContext", {}).get("runAsNonRoot") is not True:
        problems.append(f"{name}: pods do not run as non-root")
    for c in pod["containers"]:
        for m in c.get("volumeMounts", []):
            if m["name"] not in volumes:
                problems.append(f"{name}: mount {m['name']} has no volume")
        for e in c.get("env", []):
            ref = e.get("valueFrom", {}).get("configMapKeyRef")
            if ref:
                cm = configmaps.get(ref["name"])
                if cm is None or ref["key"] not in cm.get("data", {}):
                    problems.append(f"{name}: env {e['name']} reads {ref['name']}/{ref['key']}, which is not there")
        declared = {e["name"] for e in c.get("env", [])}
        for a in c.get("args", []):
            for var in __import__("re").findall(r"\$\(([A-Z_]+)\)", a):
                if var not in declared:
                    problems.append(f"{name}: args use $({var}), which the container does not declare")
        if d["kind"] == "Deployment":
            ports = {p["containerPort"] for p in c.get("ports", [])}
            for probe in ("readinessProbe", "livenessProbe"):
                grpc = c.get(probe, {}).get("grpc")
                if not grpc or grpc.get("port") not in ports:
                    problems.append(f"{name}: no gRPC {probe} on a container port")
    if d["kind"] == "Job" and ("umwelt sweep" in str(pod) or "--shard" in str(pod)):
        spec = d["spec"]
        if spec.get("completionMode") != "Indexed":
            problems.append(f"{name}: a sharded sweep must be an Indexed Job")
        shards = {e["name"]: e.get("value") for c in pod["containers"] for e in c.get("env", [])}.get("SHARDS")
        if str(spec.get("completions")) != str(shards):
            problems.append(f"{name}: SHARDS={shards} but completions={spec.get('completions')}")
        if "JOB_COMPLETION_INDEX" not in str(pod):
            problems.append(f"{name}: the shard does not come from JOB_COMPLETION_INDEX")
for p in problems:
    print("check-deploy:", p, file=sys.stderr)
sys.exit(1 if problems else 0)
PY
then
  fail "the Kubernetes manifests are inconsistent (see above)"
fi
for job in sweep factorial; do
  merge_shards=$(grep -A1 'name: SHARDS' "deploy/k8s/$job-merge.yaml" | sed -nE 's/.*value: "?([0-9]+)"?/\1/p')
  job_shards=$(grep -A1 'name: SHARDS' "deploy/k8s/$job-job.yaml" | sed -nE 's/.*value: "?([0-9]+)"?/\1/p')
  [ "$merge_shards" = "$job_shards" ] ||
    fail "deploy/k8s: the $job has SHARDS=$job_shards but its merge step SHARDS=$merge_shards"
done

# --- the Kubernetes manifests through kubectl, offline ------------------------
# (no API server to apply to): kubectl kustomize reads every object as the
# API would (apiVersion, kind, name, no duplicates) and sets the image, and
# every container must then run exactly the image deploy/container-test.sh
# builds and tests (UMWELT_IMAGE, default umwelt:latest).
image=${UMWELT_IMAGE:-umwelt:latest}
if command -v kubectl >/dev/null 2>&1; then
  kdir=$(mktemp -d)
  {
    echo "apiVersion: kustomize.config.k8s.io/v1beta1"
    echo "kind: Kustomization"
    echo "resources:"
    for f in deploy/k8s/*.yaml; do echo "  - ${f##*/}"; done
  } >"$kdir/kustomization.yaml"
  cp deploy/k8s/*.yaml "$kdir/"
  if KUBECONFIG=/dev/null kubectl kustomize "$kdir" >"$kdir/all.yaml" 2>"$kdir/err"; then
    objects=$(grep -c '^kind: ' "$kdir/all.yaml" || true)
    while read -r used; do
      [ "$used" = "$image" ] || fail "deploy/k8s: a container runs image '$used', not $image (the image deploy/container-test.sh builds)"
    done < <(sed -nE 's/^ *image: *"?([^" ]+)"?.*/\1/p' "$kdir/all.yaml" | sort -u)
    echo "check-deploy: kubectl kustomize (offline) read the $objects objects of deploy/k8s"
  else
    cat "$kdir/err" >&2
    fail "deploy/k8s: kubectl kustomize cannot read the manifests (above)"
  fi
  rm -rf "$kdir"
else
  fail "no kubectl to read deploy/k8s with (apt-get install kubernetes-client, or deploy/install-deps.sh --tests)"
fi

# --- runtime libraries --------------------------------------------------------
if [ -x "$server_bin" ] && command -v apt-cache >/dev/null && command -v dpkg >/dev/null; then
  mapfile -t runtime_pkgs < <(sed -nE 's/^runtime_pkgs=\((.*)\)$/\1/p' "$installer" | tr ' ' '\n')
  closure=$(apt-cache depends --recurse --no-recommends --no-suggests --no-conflicts \
    --no-breaks --no-replaces --no-enhances "${runtime_pkgs[@]}" 2>/dev/null |
    grep -vE '^ ' | sed 's/:.*//' | sort -u)
  for bin in "$server_bin" "$cli_bin" "$build/bin/umwelt-el" "$build/bin/umwelt-rl"; do
    [ -x "$bin" ] || continue
    while read -r lib; do
      pkg=$(dpkg -S "$(readlink -f "$lib")" 2>/dev/null || dpkg -S "$lib" 2>/dev/null || true)
      pkg=${pkg%%:*}
      if [ -z "$pkg" ]; then
        fail "$bin needs $lib, which no Debian package provides"
      elif ! grep -qx "$pkg" <<<"$closure"; then
        fail "$bin needs $lib from $pkg, which install-deps.sh --runtime does not install"
      fi
    done < <(ldd "$bin" | awk '/=> \//{print $3}')
  done
fi

if [ "$failures" -gt 0 ]; then
  echo "check-deploy: $failures problem(s)" >&2
  exit 1
fi
echo "check-deploy: Dockerfile, compose, Kubernetes and Slurm files are consistent"
