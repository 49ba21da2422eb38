#!/usr/bin/python3
"""Benchmark of the umwelt Python package (not a test): one run, ratios of
rates measured in the same run, against one embedded umwelt-server.

- raw gRPC ping-pong: the generated stubs alone, one experiment per
  ExperimentStream request, a scoped body of scope 4 with packed percepts
  (the bytes UmweltEnv sends and receives), and the unary Experiment call
  the same way; "raw" is the faster of the two in each round.
- UmweltEnv steps per second, with its default state hashes (a tick stream
  read every step) and with state_hash=False. Target: at least 0.5 x raw.
- UmweltVectorEnv(256) agent-steps per second (one request of 256
  experiments per step). Target: at least 30 x UmweltEnv. Beside it, the
  raw batch: the stubs alone sending the same requests of 256 experiments
  to as many sessions and reading nothing of the answers, the vector env's
  ceiling on this machine and server.

Each round measures everything for --seconds each, one after the other;
a ratio is the median of the rounds' ratios (each of measurements made
seconds apart), the best rates are shown too. The machine may be shared:
rates swing between rounds.

    PYTHONPATH=build/client/python/lib /usr/bin/python3 client/python/bench.py
"""

import argparse
import os
import platform
import queue
import statistics
import sys
import time

# This file sits beside the package's sources, which have no stubs until
# built: import the built package (PYTHONPATH, or installed) instead.
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]

import grpc  # noqa: E402  pylint: disable=wrong-import-position
import numpy as np  # noqa: E402  pylint: disable=wrong-import-position

import umwelt  # noqa: E402  pylint: disable=wrong-import-position
from umwelt._proto import (session_pb2, umwelt_pb2,  # noqa: E402  pylint: disable=C0413
                           umwelt_pb2_grpc, world_pb2)
from umwelt.envs import UmweltEnv, UmweltVectorEnv  # noqa: E402  pylint: disable=C0413

TICKS = 10_000_000  # sessions that do not end during a run
PATTERN = (0, 1, 0, 2)  # step, turn_left, step, turn_right


class RawAgent:
    """One scoped body driven with the generated stubs and nothing else."""

    def __init__(self, address):
        self.channel = grpc.insecure_channel(address)
        self.agents = umwelt_pb2_grpc.AgentServiceStub(self.channel)
        sessions = umwelt_pb2_grpc.SessionServiceStub(self.channel)
        config = session_pb2.SessionConfig(tick_limit=TICKS, seed=1)
        config.clock.deadline_ms = 3_600_000
        session = sessions.CreateSession(umwelt_pb2.CreateSessionRequest(config=config),
                                         timeout=10).session
        body = world_pb2.BodySpec(scoped=world_pb2.ScopedBody(scope=4, packed_percept=True))
        join = self.agents.Join(umwelt_pb2.JoinRequest(session_id=session.session_id, body=body),
                                timeout=10)
        self.ids = dict(session_id=session.session_id, agent_id=join.agent_id,
                        agent_token=join.agent_token)
        self.tick = 0

    def experiment(self, k):
        e = umwelt_pb2.Experiment(tick=self.tick, seq=self.tick + 1,
                                  experiment=PATTERN[k % 4] + 1, **self.ids)
        self.tick += 1
        return e


class RawBatch:
    """`n` scoped bodies in as many sessions, one request of n experiments
    per step, with the generated stubs and nothing else."""

    def __init__(self, address, n):
        agents = [RawAgent(address) for _ in range(n)]
        self.channel = agents[0].channel
        self.stub = agents[0].agents
        self.request = umwelt_pb2.ExperimentStreamRequest()
        for agent in agents:
            self.request.experiments.add(**agent.ids)
        self.n, self.tick = n, 0


def raw_batch(batch, seconds):
    requests = queue.SimpleQueue()
    call = batch.stub.ExperimentStream(iter(requests.get, None), timeout=3600)

    def step(k):
        for e in batch.request.experiments:
            e.tick, e.seq, e.experiment = batch.tick, batch.tick + 1, PATTERN[k % 4] + 1
        batch.tick += 1
        requests.put(batch.request)
        next(call)
    try:
        return batch.n * rate(step, seconds, 5)
    finally:
        requests.put(None)
        call.cancel()


def rate(step, seconds, chunk=50):
    """Calls of step(k) per second for `seconds`."""
    k, end = 0, time.perf_counter() + seconds
    started = time.perf_counter()
    while time.perf_counter() < end:
        for _ in range(chunk):
            step(k)
            k += 1
    return k / (time.perf_counter() - started)


def raw_stream(agent, seconds):
    requests = queue.SimpleQueue()
    call = agent.agents.ExperimentStream(iter(requests.get, None), timeout=3600)

    def step(k):
        requests.put(umwelt_pb2.ExperimentStreamRequest(experiments=[agent.experiment(k)]))
        next(call)
    try:
        return rate(step, seconds)
    finally:
        requests.put(None)
        call.cancel()


def raw_unary(agent, seconds):
    return rate(lambda k: agent.agents.Experiment(
        umwelt_pb2.ExperimentRequest(experiment=agent.experiment(k)), timeout=10), seconds)


def env_rate(env, seconds):
    return rate(lambda k: env.step(PATTERN[k % 4]), seconds)


def vector_rate(env, seconds):
    actions = [np.full(env.num_envs, a) for a in PATTERN]
    return env.num_envs * rate(lambda k: env.step(actions[k % 4]), seconds, 5)


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="per measurement and round")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--envs", type=int, default=256, help="sessions of the vector env")
    parser.add_argument("--server-bin", help="the umwelt-server (default: found as the envs "
                                              "find it)")
    args = parser.parse_args(argv)
    if not args.seconds > 0 or args.rounds < 1 or args.envs < 1:
        parser.error("--seconds must be positive, --rounds and --envs at least 1")
    return args


def main(argv):
    args = parse_args(argv)
    names = ("raw ping-pong", "raw unary", "env", "env no hash", "vector", "raw batch")
    rows = {name: [] for name in names}
    with umwelt.EmbeddedServer(args.server_bin) as server:
        address = server.address
        stream_agent, unary_agent = RawAgent(address), RawAgent(address)
        batch = RawBatch(address, args.envs)
        env = UmweltEnv(address, ticks=TICKS)
        lean = UmweltEnv(address, ticks=TICKS, state_hash=False)
        vector = UmweltVectorEnv(args.envs, address, ticks=TICKS)
        env.reset(seed=1)
        lean.reset(seed=1)
        vector.reset(seed=1)
        print(f"bench.py: {args.rounds} rounds of {args.seconds:g} s per measurement, "
              f"{os.cpu_count()} cores, Python {platform.python_version()}, grpcio "
              f"{grpc.__version__}, numpy {np.__version__}, server {server.binary}", flush=True)
        for _ in range(args.rounds):
            rows["raw ping-pong"].append(raw_stream(stream_agent, args.seconds))
            rows["raw unary"].append(raw_unary(unary_agent, args.seconds))
            rows["env"].append(env_rate(env, args.seconds))
            rows["env no hash"].append(env_rate(lean, args.seconds))
            rows["vector"].append(vector_rate(vector, args.seconds))
            rows["raw batch"].append(raw_batch(batch, args.seconds))
        for closing in (env, lean, vector):
            closing.close()
    report(rows, args)
    return 0


def report(rows, args):
    raw = [max(a, b) for a, b in zip(rows["raw ping-pong"], rows["raw unary"])]

    def median_ratio(top, bottom):
        return statistics.median(t / b for t, b in zip(top, bottom))

    def best(name):
        return max(rows[name])

    lines = [
        ("raw gRPC ping-pong round trips/s (ExperimentStream, 1 per request)",
         best("raw ping-pong"), ""),
        ("raw gRPC unary Experiment calls/s", best("raw unary"), ""),
        ("UmweltEnv steps/s (state hashes: a tick stream)", best("env"),
         f"{median_ratio(rows['env'], raw):.2f} x raw (target >= 0.5)"),
        ("UmweltEnv steps/s, state_hash=False", best("env no hash"),
         f"{median_ratio(rows['env no hash'], raw):.2f} x raw"),
        (f"UmweltVectorEnv({args.envs}) agent-steps/s", best("vector"),
         f"{median_ratio(rows['vector'], rows['env']):.1f} x UmweltEnv (target >= 30); "
         f"{median_ratio(rows['vector'], rows['env no hash']):.1f} x state_hash=False"),
        (f"raw gRPC batch of {args.envs} experiments, agent-steps/s (the ceiling)",
         best("raw batch"), f"{median_ratio(rows['raw batch'], rows['env']):.1f} x UmweltEnv; "
                            f"the vector env {median_ratio(rows['vector'], rows['raw batch']):.2f}"
                            f" x this"),
    ]
    for text, value, ratio in lines:
        print(f"{text:<68} {value:9.0f}   {ratio}")
    print("rates: the best of the rounds; ratios: the median of the rounds' paired ratios "
          "(raw: the faster of ping-pong and unary in that round)")
    for name in rows:
        print(f"  {name:<14} " + " ".join(f"{v:8.0f}" for v in rows[name]))


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
