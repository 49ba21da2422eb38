#!/usr/bin/python3
"""Checks what an example agent's run left behind against the server's view.

    check_run.py --session SESSION.json --ticks-log TICKS.txt
                 --status TRUNCATED|CLOSED [--ticks N]
                 --agent STDOUT CSV [--agent STDOUT CSV ...]
                 [--missed-ok] [--min-reconnects N] [--idles N]

SESSION.json is `umwelt session show ID --json` after the run, TICKS.txt
`umwelt watch ID --from-tick 0 --lines` (the server's record of every tick);
STDOUT the agent's standard output (with its one "summary:" line) and CSV its
--metrics-out file. Checks the CSV row by row against the server's record,
its totals against the summary and GetSession's score. Prints what it
checked; exits 1 naming the first thing that does not hold.
"""

import argparse
import csv
import json
import sys

HEADER = ["kind", "tick", "seq", "experiment", "success", "valence", "negative", "bump",
          "step", "food", "idle"]
VALENCE_TENTHS = {("step", "1"): 100, ("step", "0"): -10, ("turn_left", "1"): -3,
                  ("turn_right", "1"): -3}


class Failure(Exception):
    pass


def expect(condition, message):
    if not condition:
        raise Failure(message)


def tenths(text):
    """'-0.3' -> -3, '5210.3' -> 52103, '10' -> 100."""
    negative = text.startswith("-")
    whole, _, frac = text.lstrip("-").partition(".")
    expect(whole.isdigit() and (frac == "" or (len(frac) == 1 and frac.isdigit())),
           f"valence {text!r} is not a number with at most one decimal")
    value = int(whole) * 10 + (int(frac) if frac else 0)
    return -value if negative else value


def summary_of(stdout_path):
    with open(stdout_path, encoding="utf-8") as f:
        lines = [line.rstrip("\n") for line in f if line.startswith("summary:")]
    expect(len(lines) == 1, f"{stdout_path}: expected one 'summary:' line, found {len(lines)}")
    fields = dict(item.split("=", 1) for item in lines[0][len("summary:"):].split())
    for key in ("session", "agent", "status", "ticks", "steps", "bumps", "turns", "negative",
                "valence", "food", "idles", "missed", "reconnects"):
        expect(key in fields, f"{stdout_path}: the summary has no {key}=: {lines[0]}")
    return fields


def read_ticks_log(path, session_tick):
    """{agent_id: {tick: "idle" | (experiment, "1" | "0")}} from the lines
    "tick T agent-1 step ok (x,y) E ... | agent-2 idle (x,y) N ..."."""
    events = {}
    numbers = []
    with open(path, encoding="utf-8") as f:
        for line in f:
            if not line.startswith("tick "):
                continue
            head, _, rest = line[len("tick "):].partition(" ")
            numbers.append(int(head))
            for part in rest.split(" | "):
                words = part.split()
                expect(len(words) >= 2, f"{path}: cannot read {part!r}")
                agent, what = words[0], words[1]
                if what == "idle":
                    event = "idle"
                else:
                    expect(len(words) >= 3 and words[2] in ("ok", "fail"),
                           f"{path}: cannot read {part!r}")
                    event = (what, "1" if words[2] == "ok" else "0")
                events.setdefault(agent, {})[int(head)] = event
    expect(numbers == list(range(session_tick)),
           f"{path}: the server's record is not ticks 0 ... {session_tick - 1} "
           f"({len(numbers)} lines)")
    return events


def check_agent(session, stdout_path, csv_path, args, server_events):
    s = summary_of(stdout_path)
    session_tick = int(session["tick"])
    expect(s["session"] == session["sessionId"],
           f"summary session {s['session']} is not {session['sessionId']}")
    expect(s["status"] == args.status, f"summary status {s['status']}, expected {args.status}")
    agents = {a["agentId"]: a for a in session.get("agents", [])}
    expect(s["agent"] in agents, f"GetSession does not list {s['agent']}")
    score = agents[s["agent"]]["score"]
    steps, bumps, idles = (int(score.get(k, 0)) for k in ("steps", "bumps", "idles"))
    food = int(score.get("food", 0))
    turns = int(s["turns"])
    expect(steps + bumps + turns + idles == session_tick,
           f"{s['agent']}: the server's steps {steps} + bumps {bumps} + idles {idles} and the "
           f"agent's turns {turns} are not the {session_tick} ticks")
    for key, server in (("steps", steps), ("bumps", bumps), ("idles", idles), ("food", food)):
        expect(int(s[key]) == server, f"{s['agent']}: summary {key}={s[key]}, server {server}")
    if args.idles is not None:
        expect(idles == args.idles, f"{s['agent']}: idled {idles} ticks, expected {args.idles}")
    expect(int(s["reconnects"]) >= args.min_reconnects,
           f"{s['agent']}: reconnects={s['reconnects']}, expected at least {args.min_reconnects}")

    with open(csv_path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    expect(rows and rows[0] == HEADER, f"{csv_path}: header {rows[:1]}, expected {HEADER}")
    expect(len(rows) >= 2 and rows[-1][0] == "summary", f"{csv_path}: no summary row at the end")
    ticks, summary = rows[1:-1], rows[-1]
    expect(all(r[0] == "tick" and len(r) == len(HEADER) for r in ticks),
           f"{csv_path}: every row between the header and the summary must be a tick row")
    numbers = [int(r[1]) for r in ticks]
    seqs = [int(r[2]) for r in ticks]
    expect(all(a < b for a, b in zip(numbers, numbers[1:])),
           f"{csv_path}: tick numbers are not strictly increasing")
    expect(all(a < b for a, b in zip(seqs, seqs[1:])), f"{csv_path}: seqs are not increasing")
    expect(len(ticks) == int(s["ticks"]),
           f"{csv_path}: {len(ticks)} tick rows, the summary says ticks={s['ticks']}")
    if args.missed_ok:
        expect(len(ticks) + idles == session_tick,
               f"{csv_path}: {len(ticks)} results + {idles} idle ticks != {session_tick}")
        expect(len(ticks) > 0, f"{csv_path}: no results at all")
    else:
        expect(numbers == list(range(session_tick)),
               f"{csv_path}: tick rows are not exactly 0 ... {session_tick - 1} "
               f"({len(numbers)} rows, first {numbers[:3]}, last {numbers[-3:]})")
    total = {"success": 0, "valence": 0, "negative": 0, "bump": 0, "step": 0}
    for r in ticks:
        row = dict(zip(HEADER, r))
        key = (row["experiment"], row["success"])
        expect(key in VALENCE_TENTHS, f"{csv_path}: impossible result {key} at tick {row['tick']}")
        v = tenths(row["valence"])
        expect(v == VALENCE_TENTHS[key], f"{csv_path}: tick {row['tick']} {key} has valence "
                                         f"{row['valence']}")
        for column, value in (("negative", v < 0), ("bump", key == ("step", "0")),
                              ("step", key == ("step", "1"))):
            expect(row[column] == str(int(value)),
                   f"{csv_path}: {column} is {row[column]} at tick {row['tick']}")
        for k in ("success", "negative", "bump", "step"):
            total[k] += int(row[k])
        total["valence"] += v
    mine = server_events.get(s["agent"], {})
    for r in ticks:
        row = dict(zip(HEADER, r))
        event = mine.get(int(row["tick"]))
        expect(event == (row["experiment"], row["success"]),
               f"{csv_path}: tick {row['tick']} {row['experiment']} success={row['success']}, "
               f"the server's record says {event}")
    enacted = sorted(t for t, e in mine.items() if e != "idle")
    expect(enacted == numbers, f"{csv_path}: the server enacted {len(enacted)} experiments of "
                               f"{s['agent']}, the CSV has {len(numbers)} results")
    expect(sum(e == "idle" for e in mine.values()) == idles,
           f"the server's record and GetSession disagree on {s['agent']}'s idles")
    srow = dict(zip(HEADER, summary))
    expect(int(srow["tick"]) == len(ticks), f"{csv_path}: summary tick {srow['tick']}")
    expect(not ticks or int(srow["seq"]) == seqs[-1], f"{csv_path}: summary seq {srow['seq']}")
    for k in ("success", "negative", "bump", "step"):
        expect(int(srow[k]) == total[k], f"{csv_path}: summary {k} {srow[k]}, rows add up to "
                                         f"{total[k]}")
    expect(tenths(srow["valence"]) == total["valence"], f"{csv_path}: summary valence")
    expect(int(srow["food"]) == food and int(srow["idle"]) == idles,
           f"{csv_path}: summary food/idle {srow['food']}/{srow['idle']}, server {food}/{idles}")
    expect(total["bump"] == bumps and total["step"] == steps,
           f"{csv_path}: rows count {total['step']} steps and {total['bump']} bumps, the server "
           f"{steps} and {bumps}")
    expect(int(s["negative"]) == total["negative"], "summary negative= differs from the CSV")
    print(f"ok: {s['agent']} ({agents[s['agent']].get('name', '')}): {len(ticks)} results "
          f"as the server recorded them, {steps} steps, {bumps} bumps, {turns} turns, "
          f"{idles} idles, food {food}, "
          f"reconnects {s['reconnects']}, missed {s['missed']}")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--session", required=True)
    parser.add_argument("--ticks-log", required=True)
    parser.add_argument("--status", required=True, choices=["TRUNCATED", "CLOSED"])
    parser.add_argument("--ticks", type=int)
    parser.add_argument("--agent", nargs=2, action="append", required=True,
                        metavar=("STDOUT", "CSV"))
    parser.add_argument("--missed-ok", action="store_true")
    parser.add_argument("--min-reconnects", type=int, default=0)
    parser.add_argument("--idles", type=int)
    args = parser.parse_args()
    try:
        with open(args.session, encoding="utf-8") as f:
            session = json.load(f)
        expect(session.get("status") == f"EPISODE_STATUS_{args.status}",
               f"session status {session.get('status')}, expected {args.status}")
        if args.ticks is not None:
            expect(int(session.get("tick", 0)) == args.ticks,
                   f"session at tick {session.get('tick')}, expected {args.ticks}")
        server_events = read_ticks_log(args.ticks_log, int(session.get("tick", 0)))
        seen = set()
        for stdout_path, csv_path in args.agent:
            check_agent(session, stdout_path, csv_path, args, server_events)
            seen.add(summary_of(stdout_path)["agent"])
        expect(len(seen) == len(args.agent), "two runs report the same agent id")
    except (Failure, OSError, ValueError, KeyError) as error:
        print(f"FAIL: {error}", file=sys.stderr)
        return 1
    print(f"ok: session {session['sessionId']} {args.status} at tick {session['tick']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
