#!/usr/bin/env bash
# Two network hosts made inside the test: Linux network namespaces joined by
# a veth pair. umwelt-server runs in one (mutual TLS, an admin token, on
# 10.250.77.1), an EL and an RL agent in the other play a shared lockstep
# session through TLS. Also: from the agents' host, a client without a
# client certificate is refused, and the server is not reachable from the
# machine's own namespace.
#
#   netns_test.sh UMWELT_SERVER UMWELT UMWELT_EL UMWELT_RL MAKE_PKI
#
# Needs root (ip netns, from iproute2). Exits 77 — skipped, with the
# reason — where the namespaces cannot be made (not root, no ip, a
# container without CAP_SYS_ADMIN / CAP_NET_ADMIN).
set -euo pipefail
if [ $# -ne 5 ]; then
  echo "usage: netns_test.sh UMWELT_SERVER UMWELT UMWELT_EL UMWELT_RL MAKE_PKI" >&2
  exit 2
fi
server_bin=$1 cli=$2 el=$3 rl=$4 make_pki=$5

skip() { echo "SKIPPED: $*" >&2; exit 77; }
[ "$(id -u)" -eq 0 ] || skip "network namespaces need root (this runs as uid $(id -u))"
command -v ip >/dev/null 2>&1 || skip "no 'ip' command (Debian package iproute2)"

ns_srv="umw-srv-$$"
ns_cli="umw-cli-$$"
veth_srv="umws$$"
veth_cli="umwc$$"
srv_ip=10.250.77.1
cli_ip=10.250.77.2
work=$(mktemp -d)
server_pid=""

cleanup() {
  if [ -n "$server_pid" ]; then kill "$server_pid" 2>/dev/null || true; wait "$server_pid" 2>/dev/null || true; fi
  ip netns del "$ns_srv" 2>/dev/null || true
  ip netns del "$ns_cli" 2>/dev/null || true
  ip link del "$veth_srv" 2>/dev/null || true  # left behind by a failed step
  rm -rf "$work"
}
trap cleanup EXIT

# Every step of making the two hosts is guarded: where one fails (no
# CAP_SYS_ADMIN or CAP_NET_ADMIN, a chroot where the second "ip netns add"
# cannot "mount --make-rslave /", no veth driver) the test is skipped with
# the failing step and its error.
step() {
  if ! "$@" 2>"$work/err"; then
    skip "cannot set up the network namespaces: '$*' failed: $(tr '\n' ' ' <"$work/err")"
  fi
}
step ip netns add "$ns_srv"
step ip netns add "$ns_cli"
step ip link add "$veth_srv" type veth peer name "$veth_cli"
step ip link set "$veth_srv" netns "$ns_srv"
step ip link set "$veth_cli" netns "$ns_cli"
step ip -n "$ns_srv" addr add "$srv_ip/24" dev "$veth_srv"
step ip -n "$ns_cli" addr add "$cli_ip/24" dev "$veth_cli"
for ns in "$ns_srv" "$ns_cli"; do step ip -n "$ns" link set lo up; done
step ip -n "$ns_srv" link set "$veth_srv" up
step ip -n "$ns_cli" link set "$veth_cli" up
step ip netns exec "$ns_srv" true

"$make_pki" "$work/pki" "$srv_ip" >/dev/null
pki=$work/pki
head -c 24 /dev/urandom | od -An -tx1 | tr -d ' \n' > "$work/admin.token"

ip netns exec "$ns_srv" "$server_bin" --listen "$srv_ip:0" \
  --tls-cert "$pki/server.crt" --tls-key "$pki/server.key" --tls-client-ca "$pki/ca.crt" \
  --admin-token-file "$work/admin.token" --record-dir "$work/recordings" --log-level warn >"$work/server.out" 2>"$work/server.err" &
server_pid=$!
for _ in $(seq 100); do
  if grep -q '^listening on ' "$work/server.out" 2>/dev/null; then break; fi
  if ! kill -0 "$server_pid" 2>/dev/null; then
    echo "FAIL: the server did not start:" >&2; cat "$work/server.err" >&2; exit 1
  fi
  sleep 0.05
done
address=$(sed -n 's/^listening on //p' "$work/server.out")
[ -n "$address" ] || { echo "FAIL: no 'listening on' line" >&2; exit 1; }
echo "server in $ns_srv listening on $address"

tls=(--server "$address" --tls-ca "$pki/ca.crt" --tls-cert "$pki/client.crt" --tls-key "$pki/client.key")
in_cli() { ip netns exec "$ns_cli" "$@"; }

# The server's host is another host: not reachable from this namespace.
if "$cli" --server "$address" --timeout 1 "${tls[@]:2}" server-info >/dev/null 2>&1; then
  echo "FAIL: the server in $ns_srv is reachable from the root namespace" >&2; exit 1
fi
# From the agents' host: without a client certificate, refused.
if in_cli "$cli" --server "$address" --tls-ca "$pki/ca.crt" --timeout 5 server-info >"$work/refused" 2>&1; then
  echo "FAIL: a client without a certificate was served" >&2; exit 1
fi
grep -q "client certificate" "$work/refused" || { echo "FAIL: unclear refusal:" >&2; cat "$work/refused" >&2; exit 1; }
# Without the admin token, no session.
if in_cli "$cli" "${tls[@]}" session create >"$work/noadmin" 2>&1; then
  echo "FAIL: a session was created without the admin token" >&2; exit 1
fi
grep -q UNAUTHENTICATED "$work/noadmin" || { cat "$work/noadmin" >&2; exit 1; }

in_cli "$cli" "${tls[@]}" --admin-token-file "$work/admin.token" \
  session create --agents 2 --ticks 300 --seed 11 >"$work/created"
session=$(head -1 "$work/created")
echo "session $session created from $ns_cli"

in_cli "$el" "${tls[@]}" --session "$session" --seed 1 >"$work/el.out" 2>&1 &
el_pid=$!
in_cli "$rl" "${tls[@]}" --session "$session" --seed 2 --scope 10 >"$work/rl.out" 2>&1 &
rl_pid=$!
status=0
wait "$el_pid" || { echo "FAIL: umwelt-el exited $?:" >&2; cat "$work/el.out" >&2; status=1; }
wait "$rl_pid" || { echo "FAIL: umwelt-rl exited $?:" >&2; cat "$work/rl.out" >&2; status=1; }
[ "$status" -eq 0 ] || exit 1

in_cli "$cli" "${tls[@]}" session show "$session" >"$work/show"
grep -q TRUNCATED "$work/show" || { echo "FAIL: the session did not run to its end:" >&2; cat "$work/show" >&2; exit 1; }
grep -q "300" "$work/show" || { cat "$work/show" >&2; exit 1; }
# The server's recording of the session, in its --record-dir.
[ -s "$work/recordings/$session.umwrec" ] || { echo "FAIL: no recording $work/recordings/$session.umwrec" >&2; ls -l "$work/recordings" >&2 || true; exit 1; }
echo "PASS: an EL and an RL agent in $ns_cli played 300 ticks through mutual TLS against the server in $ns_srv"
