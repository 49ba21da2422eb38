#!/usr/bin/python3
"""Recomputes every cell of SENSITIVITY.md, FACTORIAL.md or a REPORT.md's
verdicts and trap tables from the runs' own trials.csv, windows.csv and
enactions.csv, without the project's code: an independent reading of the
claims' criteria and of the trap classification as docs/paper.md states them.

  check_claims.py DIR     DIR holds SENSITIVITY.md and sensitivity/NAME/,
                          FACTORIAL.md with choose/ and confirm/, or
                          REPORT.md and seed-set-K/

Claim 2's bootstrap interval is drawn here with Python's own generator, so
a ratio whose interval touches 1 may come out either way; such cells are
reported as "borderline" rather than as a mismatch. Exit 0 when every other
cell agrees."""
import csv
import functools
import math
import os
import random
import re
import statistics
import sys


def mean_sd(v):
    return statistics.mean(v), (statistics.stdev(v) if len(v) > 1 else 0.0)


def beats(a, b):
    if len(a) < 2 or len(b) < 2:
        return False
    (ma, sa), (mb, sb) = mean_sd(a), mean_sd(b)
    se = math.sqrt(sa * sa / len(a) + sb * sb / len(b))
    return ma - mb > 2 * se


def read(dirs):
    """The claims' data from the trials.csv and windows.csv of dirs (a seed
    set's directory, or a factorial reading's EL and RL arms)."""
    trials = [r for d in dirs for r in csv.DictReader(open(os.path.join(d, "trials.csv")))]
    arm = {r["trial"]: r["agent"] for r in trials}
    el, rl = {}, {}
    for r in trials:
        if r["agent"] == "el-foraging":
            el.setdefault((float(r["alpha"]), float(r["depth"])), []).append(float(r["food"]))
        elif r["agent"] == "rl-foraging":
            rl.setdefault((float(r["alpha"]), float(r["scope"])), []).append(float(r["food"]))
    nv, bins = {}, {}
    windows = (r for d in dirs for r in csv.DictReader(open(os.path.join(d, "windows.csv"))))
    for r in windows:
        if arm.get(r["trial"]) != "el-negative-valence":
            continue
        b = int(r["tick_begin"])
        w = nv.setdefault(r["trial"], [0.0] * 10)
        w[b // 100] += float(r["negative_valence"])
        if b < 100:
            bins.setdefault(r["trial"], [0.0] * 10)[b // 10] += float(r["negative_valence"])
    first = [w[0] for w in nv.values()]
    last = [w[-1] for w in nv.values()]
    b1 = [b[0] for b in bins.values()]
    b10 = [b[9] for b in bins.values()]
    return el, rl, first, last, b1, b10


@functools.lru_cache(maxsize=None)
def bootstrap_high(first, last):
    """The upper end of the 95 % bootstrap interval of sd(last) / sd(first)."""
    ratios = []
    rnd = random.Random(7)
    n = len(first)
    for _ in range(4000 if n > 1 else 0):
        idx = [rnd.randrange(n) for _ in range(n)]
        a = [first[i] for i in idx]
        b = [last[i] for i in idx]
        sa = statistics.stdev(a)
        ratios.append(statistics.stdev(b) / sa if sa > 0 else 0.0)
    ratios.sort()
    return ratios[int(0.975 * (len(ratios) - 1))] if ratios else 2.0


def claims(dirs, diagonal):
    el, rl, first, last, b1, b10 = read(dirs)
    out = []
    out.append(beats(first, last) or beats(b1, b10))
    high = bootstrap_high(tuple(first), tuple(last))
    out.append("borderline" if abs(high - 1) < 0.03 else high < 1)
    out.append(all(beats(rl[(0.5, s)], rl[(0.0, s)]) for s in (2.0, 4.0)))
    full = [s for (a, s) in rl if a == 0 and s >= diagonal]
    out.append(all(beats(rl[(0.0, s)], rl[(0.5, s)]) for s in full))
    out.append(beats(el[(0.0, 2.0)], rl[(0.0, 2.0)]))
    pts = [(d, f) for (a, d), v in el.items() if a == 0 for f in v]
    mx = statistics.mean(p[0] for p in pts)
    my = statistics.mean(p[1] for p in pts)
    sxx = sum((x - mx) ** 2 for x, _ in pts)
    slope = sum((x - mx) * (y - my) for x, y in pts) / sxx if sxx else 0.0
    sse = sum((y - (my + slope * (x - mx))) ** 2 for x, y in pts)
    se = math.sqrt(sse / (len(pts) - 2) / sxx) if sxx and len(pts) > 2 else 0.0
    out.append(slope < 0 and -slope > 2 * se)
    pool = lambda a: [f for (al, d), v in el.items() if al == a and d >= 10 for f in v]
    out.append(beats(pool(0.5), pool(0.0)))
    return out


def diagonal(report):
    m = re.search(r"covers this maze from δ = ([0-9.]+)", open(report).read())
    return float(m.group(1))


def check_setting(dir_, expected):
    sets = sorted((d for d in os.listdir(dir_) if d.startswith("seed-set-")),
                  key=lambda d: int(d.split("-")[-1]))
    diag = diagonal(os.path.join(dir_, "REPORT.md"))
    per_set = [claims([os.path.join(dir_, s)], diag) for s in sets]
    bad = 0
    for i, cell in enumerate(expected):
        got = [c[i] for c in per_set]
        held = sum(1 for g in got if g is True)
        border = sum(1 for g in got if g == "borderline")
        want = int(cell.split("/")[0])
        if border and held <= want <= held + border:
            print(f"  {dir_} claim {i + 1}: {cell} (borderline bootstrap)")
        elif held != want:
            print(f"  MISMATCH {dir_} claim {i + 1}: table {cell}, recomputed {held}/{len(sets)}")
            bad += 1
    trap_cells, trap_bad = check_report_traps(dir_, sets)
    return len(expected) + trap_cells, bad + trap_bad


def check_report_traps(dir_, sets):
    """The trap section of a REPORT.md: each set's share at α = 0, and the
    table of seed set 1."""
    text = open(os.path.join(dir_, "REPORT.md")).read()
    m = re.search(r"At α = 0, ((?:\d+ %(?:, )?)+) of the EL foraging runs were trapped", text)
    if not m:
        return 0, 0
    runs = [foraging_runs([os.path.join(dir_, s)]) for s in sets]
    shares = [int(x.rstrip(" %")) for x in m.group(1).split(", ")]
    got = [round(100 * trapped_share(r)) for r in runs]
    bad = 0 if all(abs(a - b) <= 0.5 for a, b in zip(shares, got)) else 1
    if bad:
        print(f"  MISMATCH {dir_} trapped shares: report {shares}, recomputed {got}")
    cells, table_bad = check_trap_table(text[m.end():], runs[0], dir_)
    return cells + 1, bad + table_bad


def main(root):
    table = os.path.join(root, "SENSITIVITY.md")
    bad = cells = 0
    if os.path.exists(table):
        for line in open(table):
            m = re.match(r"\| \[([^\]]+)\]\(([^)]+)/REPORT.md\) \|[^|]*\|(.*)\|[^|]*\|$", line.strip())
            if not m:
                continue
            expected = [c.strip().strip("*") for c in m.group(3).split("|")]
            c, b = check_setting(os.path.join(root, m.group(2)), expected)
            cells, bad = cells + c, bad + b
    elif os.path.exists(os.path.join(root, "FACTORIAL.md")):
        cells, bad = check_factorial(root)
    else:
        expected = []
        for line in open(os.path.join(root, "REPORT.md")):
            m = re.search(r"held in (\d+) of (\d+)\*\*", line)
            if m:
                expected.append(f"{m.group(1)}/{m.group(2)}")
        cells, bad = check_setting(root, expected)
    print(f"check_claims: {cells - bad} of {cells} cells recomputed from trials.csv, windows.csv and enactions.csv agree")
    return 1 if bad or cells == 0 else 0


# ---- traps: an independent reading of the classification docs/paper.md and
# the reports state (stuck, confined, cycling; at least 100 ticks to the end)

MIN_TICKS, MAX_CELLS, MAX_PERIOD = 100, 4, 12


def replay(e):
    dx, dy = (1, 0, -1, 0), (0, 1, 0, -1)
    x = y = h = 0
    cells = [(0, 0)]
    for c in e:
        if c == "S":
            x, y = x + dx[h], y + dy[h]
        elif c == "R":
            h = (h + 1) % 4
        elif c == "L":
            h = (h + 3) % 4
        cells.append((x, y))
    return cells


@functools.lru_cache(maxsize=None)
def trap_of(e):
    """(kind, from_tick) of a run's enaction letters; kind None if free."""
    n = len(e)
    lasts = lambda s, p=0: n - s >= max(MIN_TICKS, p)
    cells = replay(e)
    seen, confined = set(), 0
    for t in range(len(cells) - 1, -1, -1):
        if cells[t] not in seen and len(seen) == MAX_CELLS:
            confined = t + 1
            break
        seen.add(cells[t])
    start = confined if lasts(confined) else n + 1
    for p in range(1, MAX_PERIOD + 1):
        if n <= p:
            continue
        s = n - p
        while s > 0 and e[s - 1] == e[s - 1 + p]:
            s -= 1
        if lasts(s, 2 * p):
            start = min(start, s)
    if start > n:
        return None, None
    still = e.rfind("S") + 1
    if lasts(still):
        return "stuck", start
    kind = "confined" if len(set(cells[start:])) <= MAX_CELLS else "cycling"
    return kind, start


def foraging_runs(dirs):
    """[(alpha, depth, food, letters)] of the EL foraging runs in dirs."""
    out = []
    for d in dirs:
        path = os.path.join(d, "enactions.csv")
        if not os.path.exists(path):
            continue
        letters = {r["trial"]: r["enactions"] for r in csv.DictReader(open(path))}
        for r in csv.DictReader(open(os.path.join(d, "trials.csv"))):
            if r["agent"] == "el-foraging" and r["trial"] in letters:
                out.append((float(r["alpha"]), float(r["depth"]), float(r["food"]),
                            letters[r["trial"]]))
    return out


def trapped_share(runs, alpha=0.0):
    at = [trap_of(e)[0] is not None for a, _, _, e in runs if a == alpha]
    return sum(at) / len(at) if at else 0.0


def check_trap_table(text, runs, where):
    """Compares each row of the first trap table in text with runs."""
    rows = {}
    for a, d, _, e in runs:
        row = rows.setdefault((a, d), [0, 0, 0, 0, 0])
        kind = trap_of(e)[0]
        row[0] += 1
        if kind:
            row[1] += 1
            row[{"stuck": 2, "confined": 3, "cycling": 4}[kind]] += 1
    bad = cells = 0
    table = text[text.index("| α | d | runs | trapped |"):]
    for line in table.splitlines()[2:]:
        if not line.startswith("| "):
            break
        c = [x.strip() for x in line.strip("|").split("|")]
        want = [int(c[2]), int(c[3].split()[0]), int(c[4]), int(c[5]), int(c[6])]
        got = rows.get((float(c[0]), float(c[1])))
        cells += 1
        if got != want:
            print(f"  MISMATCH {where} traps α = {c[0]}, d = {c[1]}: table {want}, recomputed {got}")
            bad += 1
    return cells, bad


# ---- the factorial: every reading is an EL arm and an RL arm read together

EL_WORDS = {"expected": "expected", "weight×valence": "weighted"}


def keys(values):
    ties, scope, proc, prob, depth, maze, food = values
    el = [EL_WORDS[proc]] + ([prob] if prob != "–" else []) + [depth, maze, food]
    return "-".join(el), "-".join([ties, scope, maze, food])


def set_dirs(root, phase):
    base = os.path.join(root, phase)
    return [os.path.join(base, d) for d in sorted(os.listdir(base), key=lambda d: int(d.split("-")[-1]))]


def evaluate(sets, values, diagonals):
    """Per claim the per-set verdicts, the means the table shows, the trapped share."""
    el_key, rl_key = keys(values)
    diag = diagonals[values[5]]
    per_set, el_d2, rl_d2, trapped = [], [], [], []
    for s in sets:
        dirs = [os.path.join(s, "el", el_key), os.path.join(s, "rl", rl_key)]
        per_set.append(claims(dirs, diag))
        el, rl = read(dirs)[:2]
        el_d2.append(statistics.mean(el[(0.0, 2.0)]))
        rl_d2.append(statistics.mean(rl[(0.0, 2.0)]))
        trapped.append(trapped_share(foraging_runs(dirs[:1])))
    return per_set, statistics.mean(el_d2), statistics.mean(rl_d2), statistics.mean(trapped)


def cell_agrees(cell, got):
    held = sum(1 for g in got if g is True)
    border = sum(1 for g in got if g == "borderline")
    want = int(cell.strip("*").split("/")[0])
    return held <= want <= held + border


def table_rows(text, header):
    lines = text[text.index(header):].splitlines()
    out = []
    for line in lines[2:]:
        if not line.startswith("| "):
            break
        out.append([x.strip() for x in line.strip().strip("|").split("|")])
    return out


def check_factorial(root):
    text = open(os.path.join(root, "FACTORIAL.md")).read()
    diagonals = {m.group(1): float(m.group(2))
                 for m in re.finditer(r"`paper-(\w+)` from δ = ([0-9.]+)", text)}
    chosen = set_dirs(root, "choose")
    bad = cells = 0
    verdicts = {}
    for row in table_rows(text, "| rank | RL ties |"):
        values = tuple(row[1:8])
        per_set, el_d2, rl_d2, trapped = evaluate(chosen, values, diagonals)
        held_claims = []
        for i, cell in enumerate(row[8:15]):
            got = [p[i] for p in per_set]
            cells += 1
            ok = cell_agrees(cell, got)
            held_claims.append(cell.startswith("**") if ok else
                               sum(g is True for g in got) * 2 > len(got))
            if not ok:
                print(f"  MISMATCH reading {' · '.join(values)} claim {i + 1}: table {cell}, recomputed {got}")
                bad += 1
        verdicts[values] = held_claims
        figures = [(int(row[15]), sum(held_claims)), (float(row[16]), el_d2), (float(row[17]), rl_d2),
                   (float(row[18]), max(0, 50 - el_d2, el_d2 - 60) + abs(rl_d2 - 20)),
                   (float(row[19].rstrip(" %")), 100 * trapped)]
        for name, (want, got) in zip(("held", "EL d = 2", "RL δ = 2", "off", "trapped"), figures):
            cells += 1
            if abs(want - got) > 0.051 and not (name == "trapped" and abs(want - got) <= 0.5):
                print(f"  MISMATCH reading {' · '.join(values)} {name}: table {want}, recomputed {got:.2f}")
                bad += 1
    c, b = check_main_effects(text, verdicts)
    cells, bad = cells + c, bad + b
    c, b = check_confirmation(root, text, diagonals)
    cells, bad = cells + c, bad + b
    for title, values in (("### The defaults, seed set 1", defaults_of(text)),
                          ("### The best reading, seed set 1", best_of(text))):
        el_key = keys(values)[0]
        c, b = check_trap_table(text[text.index(title):],
                                foraging_runs([os.path.join(chosen[0], "el", el_key)]), title)
        cells, bad = cells + c, bad + b
    return cells, bad


def defaults_of(text):
    row = next(r for r in table_rows(text, "| rank | RL ties |") if "(defaults)" in r[0])
    return tuple(row[1:8])


def best_of(text):
    m = re.search(r"The best reading: `([^`]+)`", text)
    return tuple(v.strip() for v in m.group(1).split("·"))


def check_main_effects(text, verdicts):
    names = ["RL ties", "RL scope", "EL proclivity", "EL probability", "EL d counts", "maze", "food"]
    bad = cells = 0
    for row in table_rows(text, "| choice | value | readings |"):
        if row[0] == "every reading":
            group = list(verdicts.values())
        else:
            i = names.index(row[0])
            group = [v for k, v in verdicts.items() if k[i] == row[1]]
        for j, cell in enumerate(row[3:10]):
            cells += 1
            got = 100 * sum(v[j] for v in group) / len(group)
            if int(row[2]) != len(group) or abs(float(cell.rstrip(" %")) - got) > 0.5:
                print(f"  MISMATCH main effect {row[0]} = {row[1]} claim {j + 1}: table {cell}, recomputed {got:.0f} %")
                bad += 1
    pairs = {(int(a), int(b)) for a, b in re.findall(r"- Claims (\d) and (\d): no reading holds both", text)}
    together = {(i + 1, j + 1) for i in range(7) for j in range(i + 1, 7)
                if not any(v[i] and v[j] for v in verdicts.values())}
    cells += 1
    if pairs != together:
        print(f"  MISMATCH claims never together: table {sorted(pairs)}, recomputed {sorted(together)}")
        bad += 1
    return cells, bad


def check_confirmation(root, text, diagonals):
    chosen, fresh = set_dirs(root, "choose"), set_dirs(root, "confirm")
    columns = [(defaults_of(text), chosen), (defaults_of(text), fresh),
               (best_of(text), chosen), (best_of(text), fresh)]
    per_column = [evaluate(sets, values, diagonals)[0] for values, sets in columns]
    bad = cells = 0
    rows = table_rows(text, "| # | claim | defaults,")
    for row in rows:
        if not row[0].isdigit():
            continue
        i = int(row[0]) - 1
        for k, cell in enumerate(row[2:6]):
            cells += 1
            got = [p[i] for p in per_column[k]]
            if not cell_agrees(cell, got):
                print(f"  MISMATCH confirmation claim {i + 1} column {k + 1}: table {cell}, recomputed {got}")
                bad += 1
    return cells, bad


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
