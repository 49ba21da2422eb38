#!/usr/bin/env bash
# Integration tests of the example agents in other languages (agents/python,
# agents/node) against a real umwelt-server on 127.0.0.1:0, created sessions
# with the real CLI. CTest runs one case per test (agents/*/CMakeLists.txt).
#
#   agent_test.sh --server-bin SERVER --cli UMWELT
#                 [--python AGENT.py STUBS_DIR] [--node AGENT.js] CASE [KIND]
#
# KIND is python or node. Cases:
#   unit KIND         the agent's unit tests (RNG golden values, policy rules)
#   play KIND         a CLI-made session of 300 ticks, played to TRUNCATED
#   create KIND       the agent's own --create --ticks 120
#   closed KIND       the session is closed mid-run: exit 0, status CLOSED
#   rpc-errors KIND   unknown session: exit 1 with NOT_FOUND and the server's
#                     sentence; unreachable server: exit 1 with UNAVAILABLE
#   usage KIND        bad flags exit 2, naming the flag
#   realtime KIND     a 2 ms realtime clock: missed ticks are caught up
#   resume KIND       a proxy resets the connection mid-run: the agent
#                     re-sends the same (tick, seq) and no tick is lost
#   stop-reconnecting KIND
#                     the server is killed mid-run; SIGTERM while the agent
#                     waits to reconnect: it exits 143 within a second
#   mixed             Python and Node agents in one lockstep session
#   same-choices      equal seeds: both agents make the same choices
# Every run is bounded (timeout) and the server is stopped on exit.
set -euo pipefail

usage() { echo "usage: agent_test.sh --server-bin S --cli U [--python A S] [--node A] CASE [KIND]" >&2; exit 2; }
server_bin="" cli_bin="" py_agent="" py_stubs="" node_agent=""
while [ $# -gt 0 ]; do
  case "$1" in
    --server-bin) server_bin=$2; shift 2 ;;
    --cli) cli_bin=$2; shift 2 ;;
    --python) py_agent=$2 py_stubs=$3; shift 3 ;;
    --node) node_agent=$2; shift 2 ;;
    -*) usage ;;
    *) break ;;
  esac
done
if [ $# -lt 1 ] || [ -z "$server_bin" ] || [ -z "$cli_bin" ]; then usage; fi
case_=$1 kind=${2:-}
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
python=/usr/bin/python3
agent_timeout=90

work=$(mktemp -d)
pids=()
cleanup() {
  local rc=$?
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null || true; done
  if [ "$rc" -ne 0 ]; then
    for f in "$work"/*.out "$work"/*.err; do
      [ -s "$f" ] && { echo "--- $(basename "$f") (last lines)"; tail -n 15 "$f"; }
    done
  fi
  rm -rf "$work"
  exit "$rc"
}
trap cleanup EXIT

fail() { echo "FAIL: $*" >&2; exit 1; }

# Starts a program whose first stdout line is "listening on HOST:PORT";
# sets $listening to HOST:PORT.
start_listening() {
  local name=$1; shift
  "$@" >"$work/$name.out" 2>"$work/$name.err" &
  pids+=($!)
  listening=""
  for _ in $(seq 200); do
    # The background shell may not have created the file yet.
    listening=$(sed -n '1s/^listening on //p' "$work/$name.out" 2>/dev/null || true)
    [ -n "$listening" ] && return 0
    kill -0 "${pids[-1]}" 2>/dev/null || fail "$name exited before listening"
    sleep 0.05
  done
  fail "$name did not report its address within 10 s"
}

start_server() {
  # It ends with this script, however the script ends (--parent-pid).
  start_listening server "$server_bin" --listen 127.0.0.1:0 --log-level warn --parent-pid $$
  address=$listening
}

cli() { timeout 20 "$cli_bin" --server "$address" "$@"; }

# create_session ARGS...: sets $session to the new session's id.
create_session() {
  session=$(cli session create "$@" | head -n 1)
  [[ "$session" == s-* ]] || fail "umwelt session create $* printed '$session'"
}

# The server's view after a run: GetSession, and its record of every tick.
show_session() {
  cli session show "$session" --json >"$work/session.json"
  cli watch "$session" --from-tick 0 --lines --max-seconds 15 >"$work/ticks.txt"
}

require_agent() {
  case "$1" in
    python)
      [ -n "$py_agent" ] || fail "no --python AGENT STUBS given"
      [ -f "$py_stubs/umwelt/v1/umwelt_pb2_grpc.py" ] ||
        fail "no Python stubs in $py_stubs: build the CMake target umwelt_python_stubs"
      ;;
    node)
      [ -n "$node_agent" ] || fail "no --node AGENT given"
      command -v node >/dev/null || fail "node is not installed: run deploy/install-deps.sh"
      local modules
      modules="$(cd "$(dirname "$node_agent")" && pwd)/node_modules"
      if [ ! -d "$modules/@grpc/grpc-js" ] || [ ! -d "$modules/@grpc/proto-loader" ]; then
        fail "$modules is missing or incomplete: run deploy/install-deps.sh (it runs npm ci there)"
      fi
      ;;
    *) usage ;;
  esac
}

# agent_cmd KIND: the command line of the agent, in the array $cmd.
agent_cmd() {
  case "$1" in
    python) cmd=("$python" "$py_agent" --stubs "$py_stubs") ;;
    node) cmd=(node "$node_agent") ;;
  esac
}

# run_agent KIND NAME ARGS...: runs the agent in the foreground, output in
# $work/NAME.out and .err; sets $rc to its exit status.
run_agent() {
  local k=$1 name=$2; shift 2
  agent_cmd "$k"
  rc=0
  timeout "$agent_timeout" "${cmd[@]}" "$@" >"$work/$name.out" 2>"$work/$name.err" || rc=$?
  [ "$rc" -ne 124 ] || fail "$k agent did not finish within $agent_timeout s"
}

# start_agent KIND NAME ARGS...: runs it in the background; its pid is the
# last of $pids.
start_agent() {
  local k=$1 name=$2; shift 2
  agent_cmd "$k"
  timeout "$agent_timeout" "${cmd[@]}" "$@" >"$work/$name.out" 2>"$work/$name.err" &
  pids+=($!)
}

expect_rc() {  # expect_rc WANT NAME WHAT
  [ "$rc" -eq "$1" ] || fail "$3: exit status $rc, expected $1 (stderr: $(head -c 600 "$work/$2.err"))"
}

check() {
  "$python" "$here/check_run.py" --session "$work/session.json" --ticks-log "$work/ticks.txt" "$@"
}

case "$case_" in
  unit)
    case "$kind" in
      python)
        [ -n "$py_agent" ] || fail "no --python AGENT STUBS given"
        (cd "$(dirname "$py_agent")/tests" && PYTHONDONTWRITEBYTECODE=1 "$python" -m unittest -v policy_test)
        ;;
      node)
        [ -n "$node_agent" ] || fail "no --node AGENT given"
        command -v node >/dev/null || fail "node is not installed: run deploy/install-deps.sh"
        node --test "$(dirname "$node_agent")/test/"
        ;;
      *) usage ;;
    esac
    ;;

  play)
    require_agent "$kind"; start_server
    create_session --ticks 300 --seed 42 --name "agent_test play $kind"
    run_agent "$kind" agent --server "$address" --session "$session" --seed 5 --alpha 0.1 \
      --name "$kind play" --metrics-out "$work/agent.csv"
    expect_rc 0 agent "playing $session"
    show_session
    check --status TRUNCATED --ticks 300 --idles 0 --agent "$work/agent.out" "$work/agent.csv"
    ;;

  create)
    require_agent "$kind"; start_server
    run_agent "$kind" agent --server "$address" --create --ticks 120 --seed 9 \
      --metrics-out "$work/agent.csv"
    expect_rc 0 agent "--create --ticks 120"
    session=$(sed -n '1s/^session //p' "$work/agent.out")
    [[ "$session" == s-* ]] || fail "--create did not print 'session ID' first: $(head -n 1 "$work/agent.out")"
    show_session
    check --status TRUNCATED --ticks 120 --idles 0 --agent "$work/agent.out" "$work/agent.csv"
    ;;

  closed)
    require_agent "$kind"; start_server
    create_session --ticks 1000000
    start_agent "$kind" agent --server "$address" --session "$session" --metrics-out "$work/agent.csv"
    agent_pid=${pids[-1]}
    for _ in $(seq 400); do
      [ "$(wc -l 2>/dev/null <"$work/agent.csv" || echo 0)" -gt 100 ] && break
      kill -0 "$agent_pid" 2>/dev/null || break
      sleep 0.05
    done
    [ "$(wc -l <"$work/agent.csv")" -gt 100 ] || fail "the agent played no 100 ticks within 20 s"
    cli session close "$session" >/dev/null
    rc=0; wait "$agent_pid" || rc=$?
    expect_rc 0 agent "the agent after CloseSession"
    show_session
    check --status CLOSED --idles 0 --agent "$work/agent.out" "$work/agent.csv"
    ;;

  rpc-errors)
    require_agent "$kind"; start_server
    missing=s-0000-nosuch
    # The server's sentence, as the CLI reports it.
    sentence=$(cli session show "$missing" 2>&1 >/dev/null | sed -n 's/^umwelt: NOT_FOUND: //p' || true)
    [ -n "$sentence" ] || fail "the CLI reported no NOT_FOUND for $missing"
    run_agent "$kind" agent --server "$address" --session "$missing" --metrics-out "$work/agent.csv"
    expect_rc 1 agent "joining the unknown session $missing"
    grep -qF "Join failed: NOT_FOUND: $sentence" "$work/agent.err" ||
      fail "stderr does not name NOT_FOUND and the server's sentence '$sentence': $(cat "$work/agent.err")"
    ! grep -q '^summary:' "$work/agent.out" || fail "a summary after a failed Join"
    echo "ok: unknown session: $(cat "$work/agent.err")"
    # A port nobody listens on: the server's own, once it has stopped.
    kill "${pids[0]}"; wait "${pids[0]}" || true
    run_agent "$kind" unreachable --server "$address" --create --timeout 3
    expect_rc 1 unreachable "a server that is not there"
    grep -q "GetServerInfo failed: UNAVAILABLE: " "$work/unreachable.err" ||
      fail "stderr does not name GetServerInfo and UNAVAILABLE: $(cat "$work/unreachable.err")"
    echo "ok: unreachable server: $(cat "$work/unreachable.err")"
    ;;

  usage)
    require_agent "$kind"
    n=0
    while IFS='|' read -r flag args; do
      read -r -a argv <<<"$args"
      run_agent "$kind" "usage$n" --server 127.0.0.1:1 "${argv[@]}"
      expect_rc 2 "usage$n" "agent $args"
      grep -q -- "$flag" "$work/usage$n.err" || fail "agent $args: stderr does not name $flag: $(cat "$work/usage$n.err")"
      n=$((n + 1))
    done <<'EOF'
--alpha|--create --alpha 1.5
--alpha|--create --alpha x
--seed|--create --seed -1
--seed|--create --seed 18446744073709551616
--ticks|--create --ticks 0
--ticks|--session s-1 --ticks 5
--session|--session s-1 --create
--session|--seed 3
--bogus|--create --bogus
EOF
    echo "ok: $n usage errors exit 2 naming the flag"
    ;;

  realtime)
    require_agent "$kind"; start_server
    create_session --ticks 400 --clock realtime --period-ms 2
    run_agent "$kind" agent --server "$address" --session "$session" --metrics-out "$work/agent.csv"
    expect_rc 0 agent "playing the realtime session $session"
    show_session
    check --status TRUNCATED --ticks 400 --missed-ok --agent "$work/agent.out" "$work/agent.csv"
    ;;

  resume)
    require_agent "$kind"; start_server
    create_session --ticks 300
    # Past GetServerInfo and Join, into the experiment stream.
    start_listening proxy "$python" "$here/flaky_proxy.py" "$address" 4000
    run_agent "$kind" agent --server "$listening" --session "$session" --metrics-out "$work/agent.csv"
    expect_rc 0 agent "playing through the flaky proxy"
    grep -qx cut "$work/proxy.out" || fail "the proxy never cut the connection"
    show_session
    check --status TRUNCATED --ticks 300 --idles 0 --min-reconnects 1 \
      --agent "$work/agent.out" "$work/agent.csv"
    ;;

  stop-reconnecting)
    require_agent "$kind"; start_server
    create_session --ticks 1000000
    start_agent "$kind" agent --server "$address" --session "$session" --reconnects 8 \
      --metrics-out "$work/agent.csv"
    agent_pid=${pids[-1]}
    for _ in $(seq 400); do
      [ "$(wc -l 2>/dev/null <"$work/agent.csv" || echo 0)" -gt 20 ] && break
      sleep 0.05
    done
    [ "$(wc -l <"$work/agent.csv")" -gt 20 ] || fail "the agent played no 20 ticks within 20 s"
    kill -KILL "${pids[0]}"; wait "${pids[0]}" 2>/dev/null || true
    # Into the backoff before its fourth attempt (1.6 s): well past any
    # answer from the server.
    for _ in $(seq 200); do
      grep -q "attempt 3 of 8" "$work/agent.err" && break
      sleep 0.05
    done
    grep -q "attempt 3 of 8" "$work/agent.err" || fail "the agent did not try to reconnect 3 times within 10 s"
    sleep 0.3
    start=$(date +%s%N)
    kill -TERM "$agent_pid"
    # A supervisor may signal twice (timeout: the child, then its group):
    # the second, while the agent leaves, must not change how it ends.
    sleep 0.02
    kill -TERM "$agent_pid" 2>/dev/null || true
    rc=0; wait "$agent_pid" || rc=$?
    ms=$((($(date +%s%N) - start) / 1000000))
    expect_rc 143 agent "SIGTERM while reconnecting"
    [ "$ms" -lt 1000 ] || fail "the agent took $ms ms to stop after SIGTERM (at most 1000)"
    grep -q "stopped by SIGTERM" "$work/agent.err" || fail "stderr does not say it was stopped by SIGTERM"
    echo "ok: stopped $ms ms after SIGTERM, while reconnecting, exit 143"
    ;;

  mixed)
    require_agent python; require_agent node; start_server
    create_session --ticks 300 --agents 2 --clock lockstep --deadline-ms 30000
    start_agent python py --server "$address" --session "$session" --seed 1 --metrics-out "$work/py.csv"
    py_pid=${pids[-1]}
    start_agent node node --server "$address" --session "$session" --seed 2 --metrics-out "$work/node.csv"
    node_pid=${pids[-1]}
    rc=0; wait "$py_pid" || rc=$?
    expect_rc 0 py "the Python agent in the shared session"
    rc=0; wait "$node_pid" || rc=$?
    expect_rc 0 node "the Node agent in the shared session"
    show_session
    check --status TRUNCATED --ticks 300 --idles 0 \
      --agent "$work/py.out" "$work/py.csv" --agent "$work/node.out" "$work/node.csv"
    ;;

  same-choices)
    require_agent python; require_agent node; start_server
    create_session --ticks 300 --seed 77
    first=$session
    run_agent python py --server "$address" --session "$session" --seed 123 --alpha 0.25 \
      --metrics-out "$work/py.csv"
    expect_rc 0 py "the Python agent"
    show_session
    check --status TRUNCATED --ticks 300 --agent "$work/py.out" "$work/py.csv"
    create_session --ticks 300 --seed 77
    run_agent node node --server "$address" --session "$session" --seed 123 --alpha 0.25 \
      --metrics-out "$work/node.csv"
    expect_rc 0 node "the Node agent"
    show_session
    check --status TRUNCATED --ticks 300 --agent "$work/node.out" "$work/node.csv"
    cmp "$work/py.csv" "$work/node.csv" ||
      fail "same seeds, different choices: $(diff "$work/py.csv" "$work/node.csv" | head -n 5)"
    py_summary=$(grep '^summary:' "$work/py.out" | sed "s/session=$first //")
    node_summary=$(grep '^summary:' "$work/node.out" | sed "s/session=$session //")
    [ "$py_summary" = "$node_summary" ] || fail "summaries differ: '$py_summary' vs '$node_summary'"
    echo "ok: identical metrics and summaries: $py_summary"
    ;;

  *) usage ;;
esac
