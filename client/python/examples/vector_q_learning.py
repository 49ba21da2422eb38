#!/usr/bin/python3
"""The Q-learning of q_learning.py over N sessions at once: a vector env
steps all of them with one request per step, and one Q-table learns from
the N transitions of every step (numpy in, numpy out).

    PYTHONPATH=build/client/python/lib /usr/bin/python3 \\
        client/python/examples/vector_q_learning.py --envs 64 --steps 3000

The vector env resets an env on the step after its episode ended (Gymnasium's
next-step autoreset): that step's transition is not learnt from.
"""

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from q_learning import STATES, features, positive_int  # noqa: E402  pylint: disable=C0413

from umwelt.envs import UmweltVectorEnv  # noqa: E402  pylint: disable=C0413


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--envs", type=positive_int, default=64, help="sessions played at once")
    parser.add_argument("--steps", type=positive_int, default=3000, help="steps of all envs")
    parser.add_argument("--ticks", type=positive_int, default=1000, help="ticks per episode")
    parser.add_argument("--seed", type=int, default=0, help="env i's first world seed is SEED + i")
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
    alpha, gamma = 0.1, 0.95
    returns, finished = np.zeros(args.envs), []
    with UmweltVectorEnv(args.envs, args.server, ticks=args.ticks) as envs:
        obs, _ = envs.reset(seed=args.seed)
        s = features(obs["cells"], obs["heading"])
        restarting = np.zeros(args.envs, bool)
        started = time.perf_counter()
        for step in range(args.steps):
            epsilon = max(0.05, 1.0 - step / (0.6 * args.steps))
            explore = rng.random(args.envs) < epsilon
            actions = np.where(explore, rng.integers(0, 3, args.envs), q[s].argmax(axis=1))
            obs, rewards, terminations, truncations, _ = envs.step(actions)
            s2 = features(obs["cells"], obs["heading"])
            learn = ~restarting
            target = rewards + gamma * q[s2].max(axis=1) * ~terminations
            np.add.at(q, (s[learn], actions[learn]), alpha * (target - q[s, actions])[learn])
            returns += np.where(learn, rewards, 0.0)
            done = terminations | truncations
            if done.any():
                ended = returns[done]
                finished.extend(ended.tolist())
                returns[done] = 0.0
                print(f"step {step + 1:6d}  epsilon {epsilon:.2f}  {ended.size} episodes ended, "
                      f"mean return {ended.mean():8.2f}", flush=True)
            s, restarting = s2, done
        seconds = time.perf_counter() - started
    print(f"{args.envs * args.steps} agent-steps in {seconds:.1f} s "
          f"({args.envs * args.steps / seconds:.0f} per second); {len(finished)} episodes, "
          f"first mean return {np.mean(finished[:args.envs]) if finished else float('nan'):.2f}, "
          f"last {np.mean(finished[-args.envs:]) if finished else float('nan'):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
