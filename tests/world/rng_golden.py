#!/usr/bin/env python3
"""Independent reference for server/world/rng.h, with Python's big integers.

Prints the golden values that tests/world/rng_test.cc pins, and the
generated mazes that tests/world/maze_test.cc pins. It shares no code with
the C++ implementation; it follows docs/determinism.md. Run:
    python3 tests/world/rng_golden.py
"""

import math

M64 = (1 << 64) - 1
GAMMA = 0x9E3779B97F4A7C15
STREAM = 0xD1B54A32D192ED03


def splitmix64(state):
    """Returns (new_state, output)."""
    state = (state + GAMMA) & M64
    z = state
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & M64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & M64
    return state, z ^ (z >> 31)


def derive_seed(base, stream):
    x = base ^ ((stream * STREAM) & M64)
    _, y = splitmix64(x)
    _, z = splitmix64(y)
    return z


def rotl(x, k):
    return ((x << k) | (x >> (64 - k))) & M64


class Rng:
    def __init__(self, seed=None, state=None):
        if state is not None:
            self.s = list(state)
            return
        s = seed
        self.s = []
        for _ in range(4):
            s, out = splitmix64(s)
            self.s.append(out)

    def next(self):
        s = self.s
        result = (rotl((s[1] * 5) & M64, 7) * 9) & M64
        t = (s[1] << 17) & M64
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = rotl(s[3], 45)
        return result

    def uniform(self, n):
        if n == 0:
            return 0
        m = self.next() * n
        low = m & M64
        if low < n:
            t = ((1 << 64) - n) % n
            while low < t:
                m = self.next() * n
                low = m & M64
        return m >> 64

    def uniform_real(self):
        # Exact: a 53-bit integer times 2^-53 is representable.
        return (self.next() >> 11) * 2.0**-53

    def shuffle(self, v):
        for i in range(len(v), 1, -1):
            j = self.uniform(i)
            v[i - 1], v[j] = v[j], v[i - 1]
        return v


def fnv1a64(data):
    h = 0xCBF29CE484222325
    for b in data:
        h = ((h ^ b) * 0x100000001B3) & M64
    return h


def connected(walls, w, h):
    """Plain flood fill over every free cell (4-neighbourhood)."""
    free = [i for i in range(w * h) if not walls[i]]
    seen, stack = {free[0]}, [free[0]]
    while stack:
        i = stack.pop()
        x, y = i % w, i // w
        for nx, ny in ((x, y - 1), (x + 1, y), (x, y + 1), (x - 1, y)):
            n = ny * w + nx
            if 0 <= nx < w and 0 <= ny < h and not walls[n] and n not in seen:
                seen.add(n)
                stack.append(n)
    return len(seen) == len(free)


def generate_maze(w, h, seed, density):
    """Maze::Generate: returns the canonical text (Maze::ToText)."""
    rng, cells = Rng(seed), w * h
    x = density * cells  # a double, as in C++
    target = math.floor(x) + (1 if x - math.floor(x) >= 0.5 else 0)  # llround
    block = max(1, min(w, h) // 8)
    walls, count = [0] * cells, 0
    for _ in range(256 + 4 * target):
        if count >= target:
            break
        remaining = target - count
        bw = 1 + rng.uniform(block)
        bh = 1 + rng.uniform(block)
        bw = min(bw, remaining)
        bh = min(bh, max(1, remaining // bw))
        bx = rng.uniform(w - bw + 1)
        by = rng.uniform(h - bh + 1)
        new = [y * w + x for y in range(by, by + bh) for x in range(bx, bx + bw)
               if not walls[y * w + x]]
        if not new or len(new) >= cells - count:
            continue
        for i in new:
            walls[i] = 1
        if connected(walls, w, h):
            count += len(new)
        else:
            for i in new:
                walls[i] = 0
    text = ["#" if walls[i] else "." for i in range(cells)]
    text[walls.index(0)] = "S"
    return "".join("".join(text[y * w:(y + 1) * w]) + "\n" for y in range(h))


def self_check():
    # Published outputs: SplitMix64 seeded with 1234567 (Vigna's
    # splitmix64.c) and xoshiro256** from the state {1, 2, 3, 4}.
    s, out = 1234567, []
    for _ in range(5):
        s, o = splitmix64(s)
        out.append(o)
    assert out == [6457827717110365317, 3203168211198807973,
                   9817491932198370423, 4593380528125082431,
                   16408922859458223821], out
    r = Rng(state=[1, 2, 3, 4])
    got = [r.next() for _ in range(6)]
    assert got == [11520, 0, 1509978240, 1215971899390074240,
                   1216172134540287360, 607988272756665600], got


# The built-in paper-8x10 maze as Maze::ToText() writes it (no comment
# line); its fingerprint identifies it in every state hash.
PAPER_8X10 = (
    "S...#.....\n"
    ".##.#..#..\n"
    "....#..#..\n"
    ".#......#.\n"
    ".#..##..#.\n"
    ".#...#....\n"
    "...#.#.##.\n"
    "...#......\n")


def h(x):
    return "0x%016xULL" % x


def main():
    self_check()
    print("// SplitMix64 from state 0, five outputs")
    s, out = 0, []
    for _ in range(5):
        s, o = splitmix64(s)
        out.append(h(o))
    print(", ".join(out))
    print("// DeriveSeed(base, stream)")
    for base, stream in [(0, 0), (0, 1), (1, 0), (42, 7),
                         (0xDEADBEEF, 1000), (M64, M64)]:
        print("{%s, %s, %s}," % (h(base), h(stream), h(derive_seed(base, stream))))
    print("// Rng(seed): state, then six Next()")
    for seed in [0, 1, 42, 0xDEADBEEF]:
        r = Rng(seed)
        state = [h(w) for w in r.s]
        nxt = [h(r.next()) for _ in range(6)]
        print("seed %d: state {%s}\n  next {%s}" % (seed, ", ".join(state),
                                                   ", ".join(nxt)))
    print("// Rng(7).Uniform(n) for n in order")
    ns = [1, 2, 3, 6, 10, 100, (1 << 32) + 1, (1 << 63) + (1 << 62), M64,
          3, 1000000007]
    r = Rng(7)
    for n in ns:
        print("{%s, %s}," % (h(n), h(r.uniform(n))))
    print("// Rng(7) state after those draws")
    print(", ".join(h(w) for w in r.s))
    print("// Lemire rejection: first seed whose first Uniform(3 * 2^62) rejects")
    n = 3 << 62
    for seed in range(1000):
        probe = Rng(seed)
        if (probe.next() * n) & M64 < ((1 << 64) - n) % n:
            r = Rng(seed)
            value = r.uniform(n)
            draws, q = 0, Rng(seed)
            while q.s != r.s:
                q.next()
                draws += 1
            print("seed %d: %s after %d draws" % (seed, h(value), draws))
            break
    print("// Rng(42).UniformReal() x4 (hex floats)")
    r = Rng(42)
    print(", ".join(r.uniform_real().hex() for _ in range(4)))
    print("// Rng(seed).Shuffle(0..9)")
    for seed in [0, 1, 2024]:
        print(seed, Rng(seed).shuffle(list(range(10))))
    print("// Rng(seed).Shuffle(0..1) for seeds 0..15: element 0")
    print([Rng(seed).shuffle([0, 1])[0] for seed in range(16)])
    print("// Maze::Generate(w, h, seed, density): fingerprint, walls")
    for args in [(16, 16, 5, 0.3), (32, 32, 11, 0.2), (100, 60, 12, 0.3),
                 (10, 8, 3, 0.45)]:
        text = generate_maze(*args)
        print(args, h(fnv1a64(text.encode())), text.count("#"))
    print("// Maze::Generate(16, 16, 5, 0.3).ToText()")
    print(generate_maze(16, 16, 5, 0.3), end="")
    print("// Maze::Builtin(\"paper-8x10\"): fingerprint of its ToText()")
    print(h(fnv1a64(PAPER_8X10.encode())))


if __name__ == "__main__":
    main()
