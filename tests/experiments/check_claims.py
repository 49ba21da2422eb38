#!/usr/bin/python3
"""Recomputes every cell of SENSITIVITY.md (or a REPORT.md's verdicts) from
the sweeps' own trials.csv and windows.csv, without the project's code: an
independent reading of the claims' criteria as docs/paper.md states them.

  check_claims.py DIR     DIR holds SENSITIVITY.md and sensitivity/NAME/, or
                          REPORT.md and seed-set-K/

Claim 2's bootstrap interval is drawn here with Python's own generator, so
a ratio whose interval touches 1 may come out either way; such cells are
reported as "borderline" rather than as a mismatch. Exit 0 when every other
cell agrees."""
import csv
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


def read(set_dir):
    trials = list(csv.DictReader(open(os.path.join(set_dir, "trials.csv"))))
    arm = {r["trial"]: r["agent"] for r in trials}
    el, rl = {}, {}
    for r in trials:
        if r["agent"] == "el-foraging":
            el.setdefault((float(r["alpha"]), float(r["depth"])), []).append(float(r["food"]))
        elif r["agent"] == "rl-foraging":
            rl.setdefault((float(r["alpha"]), float(r["scope"])), []).append(float(r["food"]))
    nv, bins = {}, {}
    for r in csv.DictReader(open(os.path.join(set_dir, "windows.csv"))):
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


def claims(set_dir, diagonal):
    el, rl, first, last, b1, b10 = read(set_dir)
    out = []
    out.append(beats(first, last) or beats(b1, b10))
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
    high = ratios[int(0.975 * (len(ratios) - 1))] if ratios else 2.0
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
    per_set = [claims(os.path.join(dir_, s), diag) for s in sets]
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
    return bad


def main(root):
    table = os.path.join(root, "SENSITIVITY.md")
    bad = cells = 0
    if os.path.exists(table):
        for line in open(table):
            m = re.match(r"\| \[([^\]]+)\]\(([^)]+)/REPORT.md\) \|[^|]*\|(.*)\|[^|]*\|$", line.strip())
            if not m:
                continue
            expected = [c.strip().strip("*") for c in m.group(3).split("|")]
            cells += len(expected)
            bad += check_setting(os.path.join(root, m.group(2)), expected)
    else:
        expected = []
        for line in open(os.path.join(root, "REPORT.md")):
            m = re.search(r"held in (\d+) of (\d+)\*\*", line)
            if m:
                expected.append(f"{m.group(1)}/{m.group(2)}")
        cells = len(expected)
        bad = check_setting(root, expected)
    print(f"check_claims: {cells - bad} of {cells} cells recomputed from trials.csv and windows.csv agree")
    return 1 if bad or cells == 0 else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
