#!/usr/bin/env bash
# A generic client (buf curl) lists and calls the server's methods through
# reflection, and checks health. Usage: reflection_test.sh SERVER BUF
set -euo pipefail
server=$1 buf=$2
out=$(mktemp -d)
trap 'kill "$pid" 2>/dev/null || true; rm -rf "$out"' EXIT
"$server" --listen 127.0.0.1:0 --log-level warn >"$out/stdout" &
pid=$!
for _ in $(seq 100); do
  grep -q '^listening on ' "$out/stdout" 2>/dev/null && break
  sleep 0.05
done
address=$(sed -n 's/^listening on //p' "$out/stdout")
[ -n "$address" ] || { echo "server did not report its address"; exit 1; }
curl_() { timeout 20 "$buf" curl --protocol grpc --http2-prior-knowledge "$@"; }

methods=$(curl_ --list-methods "http://$address")
for m in umwelt.v1.AgentService/ExperimentStream umwelt.v1.SessionService/StreamTicks \
         umwelt.v1.ServerService/GetServerInfo grpc.health.v1.Health/Check \
         umwelt.v1.RecordingService/StreamRecording; do
  grep -qx "$m" <<<"$methods" || { echo "reflection does not list $m"; echo "$methods"; exit 1; }
done
curl_ "http://$address/umwelt.v1.ServerService/GetServerInfo" | grep -q '"protocol": "umwelt.v1"'
curl_ "http://$address/grpc.health.v1.Health/Check" | grep -q '"status": "SERVING"'
created=$(curl_ -d '{"config": {"tickLimit": "5"}}' "http://$address/umwelt.v1.SessionService/CreateSession")
grep -q '"sessionId": "s-' <<<"$created" || { echo "CreateSession through reflection failed: $created"; exit 1; }
echo "reflection and health: ok"
