#!/usr/bin/env bash
# Checks that every #include of the project's own headers points down the
# layers (docs/architecture.md), never up or sideways:
#
#   proto (generated: umwelt/…, grpc/health/…)
#   world            the pure core
#   wire             proto <-> world, configs, status, TLS files
#   server/record    recording files
#   server/service   sessions, services, recorder, embeddable server
#   server/main.cc   umwelt-server
#   client           the client library (client/python, the Python package,
#                    has no C++: its only dependency is proto/)
#   agents/el, agents/rl   the agents' logic (world only)
#   agents/harness   the agents' gRPC harness (client, el, rl; no server)
#   experiments      sweeps, the runner, the report
#   tools/web        the web viewer's gateway (proto, world, wire,
#                    server/record, client, agents/el only)
#   tools            umwelt, umwelt-el, umwelt-rl
#
# tests/, fuzz/ and the benchmarks may include anything. Prints each
# offending line as FILE:LINE: and exits 1 when there is one.
#   deploy/check-layers.sh
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

# The layer of a path, as the prefix that names it.
layer_of() {
  case "$1" in
    world/*) echo world ;;
    wire/*) echo wire ;;
    server/record/*) echo server/record ;;
    server/service/*) echo server/service ;;
    server/*) echo server ;;
    client/*) echo client ;;
    agents/el/*) echo agents/el ;;
    agents/rl/*) echo agents/rl ;;
    agents/harness/*) echo agents/harness ;;
    experiments/*) echo experiments ;;
    tools/web/*) echo tools/web ;;
    tools/*) echo tools ;;
    tests/* | fuzz/*) echo tests ;;
    umwelt/* | grpc/health/*) echo proto ;;
    *) echo other ;;
  esac
}

# The layers each layer may include (besides itself).
allowed() {
  case "$1" in
    world) echo "" ;;
    wire) echo "proto world" ;;
    server/record) echo "proto world wire" ;;
    server/service) echo "proto world wire server/record" ;;
    server) echo "proto world wire server/record server/service" ;;
    client) echo "proto world wire" ;;
    agents/el | agents/rl) echo "world" ;;
    agents/harness) echo "proto world wire client agents/el agents/rl" ;;
    experiments) echo "proto world wire server/record server/service client agents/el agents/rl agents/harness" ;;
    tools/web) echo "proto world wire server/record client agents/el" ;;
    tools) echo "proto world wire server/record server/service server client agents/el agents/rl agents/harness experiments tools/web" ;;
    *) echo "*" ;;
  esac
}

status=0
checked=0
while IFS= read -r file; do
  from=$(layer_of "$file")
  ok=$(allowed "$from")
  [ "$ok" = "*" ] && continue
  checked=$((checked + 1))
  while IFS=: read -r line text; do
    header=$(sed -E 's/^[[:space:]]*#[[:space:]]*include[[:space:]]+"([^"]+)".*/\1/' <<<"$text")
    to=$(layer_of "$header")
    [ "$to" = other ] && continue
    [ "$to" = "$from" ] && continue
    case " $ok " in *" $to "*) continue ;; esac
    echo "$file:$line: $from may not include $header ($to)"
    status=1
  done < <(grep -nE '^[[:space:]]*#[[:space:]]*include[[:space:]]+"' "$file" || true)
done < <(git ls-files -- '*.cc' '*.h')

if [ "$status" = 0 ]; then
  echo "check-layers: $checked files, every include points down the layers"
fi
exit "$status"
