#!/usr/bin/python3
"""Tabular Q-learning on a scoped body, through the Gymnasium API.

The agent sees what UmweltEnv gives a scoped body (the cells within its
scope, its heading) and keeps a Q-table over a small state of its own: the
kinds of the cells ahead, to its left and to its right, and where the
nearest food it perceives lies (ahead, left, right, behind, none in view).
It learns from the session's rewards (+5 food, +0.04 a free cell, -9 a
bump), epsilon-greedy with epsilon decaying over the episodes to 0.05, then
plays what it learnt and a random policy on the same new seeds.

    PYTHONPATH=build/client/python/lib /usr/bin/python3 \\
        client/python/examples/q_learning.py --episodes 30

(or with the package installed: venv/bin/python client/python/examples/q_learning.py).
Default: the paper's maze on an embedded server; --server HOST:PORT plays
on a running one.
"""

import argparse
import sys

import numpy as np

from umwelt.envs import UmweltEnv

# Cell kinds in observations: 0 not perceived, 1 free, 2 wall, 3 food, 4 body.
KINDS = 5
# The food's direction in the body's frame: ahead, left, right, behind, none.
FOOD_DIRECTIONS = 5
STATES = KINDS ** 3 * FOOD_DIRECTIONS
# Heading 0 N, 1 E, 2 S, 3 W: the step each makes.
DX = np.array([0, 1, 0, -1])
DY = np.array([-1, 0, 1, 0])


def features(cells: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """The state index of each body of a batch: cells (N, S, S) around the
    bodies (north up), heading (N,)."""
    n, side, _ = cells.shape
    r = side // 2
    rows = np.arange(n)
    left, right = (heading + 3) % 4, (heading + 1) % 4
    ahead_kind = cells[rows, r + DY[heading], r + DX[heading]]
    left_kind = cells[rows, r + DY[left], r + DX[left]]
    right_kind = cells[rows, r + DY[right], r + DX[right]]
    return ((ahead_kind * KINDS + left_kind) * KINDS + right_kind) * FOOD_DIRECTIONS \
        + food_direction(cells, heading)


def food_direction(cells: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """Where the nearest perceived food is, in each body's frame: 0 ahead,
    1 left, 2 right, 3 behind, 4 none in view."""
    n, side, _ = cells.shape
    r = side // 2
    dy, dx = np.mgrid[-r:r + 1, -r:r + 1]
    distance = np.where(cells == 3, np.abs(dx) + np.abs(dy), np.iinfo(np.int64).max)
    nearest = distance.reshape(n, -1).argmin(axis=1)
    seen = distance.reshape(n, -1)[np.arange(n), nearest] != np.iinfo(np.int64).max
    fx, fy = dx.reshape(-1)[nearest], dy.reshape(-1)[nearest]
    forward = fx * DX[heading] + fy * DY[heading]
    lateral = fx * DX[(heading + 1) % 4] + fy * DY[(heading + 1) % 4]  # > 0: to the right
    out = np.where(forward >= np.abs(lateral), 0, np.where(lateral < 0, 1, 2))
    out = np.where((forward < 0) & (np.abs(lateral) <= -forward), 3, out)
    return np.where(seen, out, 4)


def state_of(obs) -> int:
    return int(features(obs["cells"][None], np.array([obs["heading"]]))[0])


def episode(env, q, rng, seed, epsilon, alpha=0.1, gamma=0.95, learn=True):
    """One episode; (return, food eaten)."""
    obs, info = env.reset(seed=seed)
    s, total, done = state_of(obs), 0.0, False
    while not done:
        if epsilon >= 1 or rng.random() < epsilon:
            a = int(rng.integers(3))
        else:
            a = int(q[s].argmax())
        obs, reward, terminated, truncated, info = env.step(a)
        s2 = state_of(obs)
        done = terminated or truncated
        if learn:
            target = reward + (0.0 if terminated else gamma * q[s2].max())
            q[s, a] += alpha * (target - q[s, a])
        s, total = s2, total + reward
    return total, info["food"]


def positive_int(text):
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, not {value}")
    return value


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=positive_int, default=30, help="training episodes")
    parser.add_argument("--ticks", type=positive_int, default=1000, help="ticks per episode")
    parser.add_argument("--eval", type=positive_int, default=3,
                        help="greedy and random episodes compared at the end")
    parser.add_argument("--seed", type=int, default=0, help="the first episode's world seed")
    parser.add_argument("--server", metavar="HOST:PORT",
                        help="a running umwelt-server (default: an embedded one)")
    args = parser.parse_args(argv)
    if args.seed < 0:
        parser.error("--seed must be at least 0")
    return args


def main(argv):
    args = parse_args(argv)
    rng = np.random.default_rng(args.seed)
    q = np.zeros((STATES, 3))
    with UmweltEnv(args.server, ticks=args.ticks) as env:
        for k in range(args.episodes):
            epsilon = max(0.05, 1.0 - k / max(1, 0.6 * args.episodes))
            total, food = episode(env, q, rng, args.seed + k, epsilon)
            print(f"episode {k + 1:3d}  epsilon {epsilon:.2f}  return {total:8.2f}  "
                  f"food {food:3d}", flush=True)
        # Epsilon stays at its floor: a purely greedy policy can circle
        # where it sees nothing.
        seeds = [args.seed + 10_000 + k for k in range(args.eval)]
        learnt = [episode(env, q, rng, s, 0.05, learn=False)[1] for s in seeds]
        randomly = [episode(env, q, rng, s, 1.0, learn=False)[1] for s in seeds]
    print(f"food per episode on {args.eval} new seeds: learnt (epsilon 0.05) "
          f"{np.mean(learnt):.1f}, random {np.mean(randomly):.1f}; states visited "
          f"{int((q != 0).any(1).sum())} of {STATES}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
