"""What the three envs share: their settings, the server they play on, the
observations of each kind of body, and an episode (one session, its agents
and its tick stream).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import grpc
import numpy as np

from umwelt import errors
from umwelt._proto import session_pb2, world_pb2
from umwelt.agent import CLOSED, TRUNCATED, Seat
from umwelt.client import Client
from umwelt.config import MAX_U64, body_spec, check_float, check_int, session_config
from umwelt.envs._compat import spaces
from umwelt.server import EmbeddedServer
from umwelt.world import WorldView

# Actions 0, 1, 2 are these experiments (ExperimentType = action + 1).
ACTIONS = ("step", "turn_left", "turn_right")
# The paper's valences of the primitive interactions.
PAPER_VALENCES = {"step": 10.0, "bump": -1.0, "turn_left": -0.3, "turn_right": -0.3}
# An enactive body's observation: NOTHING_YET after reset, then
# 1 + 2 * action + success for the interaction it enacted.
NOTHING_YET = 0
ENACTIVE_OBSERVATIONS = 7
BODIES = ("scoped", "enactive")
_ENDED = (TRUNCATED, CLOSED)


def interaction(observation: int):
    """(action, success) of an enactive body's observation, or None for
    NOTHING_YET."""
    value = int(observation)
    if not 0 <= value < ENACTIVE_OBSERVATIONS:
        raise ValueError(f"an enactive observation is 0 ... 6, not {observation!r}")
    return None if value == NOTHING_YET else ((value - 1) // 2, bool((value - 1) % 2))


def check_action(action, argument: str = "action") -> int:
    """An action 0 (step), 1 (turn_left) or 2 (turn_right) as an int."""
    if isinstance(action, np.ndarray) and action.shape == ():
        action = action.item()
    if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)):
        raise TypeError(f"{argument} must be an integer 0 (step), 1 (turn_left) or 2 "
                        f"(turn_right), not {action!r}")
    if not 0 <= int(action) <= 2:
        raise ValueError(f"{argument} must be 0 (step), 1 (turn_left) or 2 (turn_right), "
                         f"not {int(action)}")
    return int(action)


def check_options(options) -> None:
    """reset()'s options: None or a dict. Its keys are not used: the
    Gymnasium and PettingZoo checkers pass keys of their own."""
    if options is not None and not isinstance(options, Mapping):
        raise TypeError(f"options must be a dict or None, not {type(options).__name__}")


def check_seed(seed):
    return None if seed is None else check_int("seed", seed, 0, MAX_U64)


def draw_world_seed(rng: np.random.Generator) -> int:
    """The world seed of a reset without one: drawn from the env's
    np_random, so that a seeded reset fixes the seeds of the resets after it."""
    return int(rng.integers(0, 1 << 63))


class Settings:
    """An env's options, checked once (ValueError or TypeError naming the bad
    one), and the session config they make."""

    def __init__(self, *, body, scope, maze, ticks, config, intrinsic_reward, valences,
                 state_hash, render_mode, deadline_ms, name, timeout, wait, reconnects,
                 render_modes=("ansi",)):
        self.bodies = self._bodies(body)
        self.scope = None
        if "scoped" in self.bodies:
            self.scope = check_float("scope", scope, 0.0, 1e6, low_open=True)
        self.intrinsic_reward = bool(intrinsic_reward)
        if self.intrinsic_reward and "enactive" not in self.bodies:
            raise ValueError("intrinsic_reward is for enactive bodies (a scoped body receives "
                             "the session's rewards)")
        self.valences = self._valences(valences)
        if render_mode is not None and render_mode not in render_modes:
            raise ValueError(f"render_mode must be None or one of {', '.join(render_modes)}, "
                             f"not {render_mode!r}")
        self.render_mode = render_mode
        self.state_hash = bool(state_hash)
        self.watch = self.state_hash or render_mode is not None
        self.name = name if isinstance(name, str) else str(name)
        self.timeout = check_float("timeout", timeout, 0.0, None, low_open=True)
        self.wait = check_float("wait", wait, 0.0, None, low_open=True)
        self.reconnects = check_int("reconnects", reconnects, 0)
        # Unset here and in the config: the paper's maze and tick limit, and
        # a lockstep deadline of an hour (a learner may pause between steps).
        self.base = session_config(config, maze=maze, ticks=ticks, deadline_ms=deadline_ms)
        if not self.base.HasField("maze"):
            self.base.maze.builtin = "paper-8x10"
        if not self.base.HasField("tick_limit"):
            self.base.tick_limit = 1000
        if not self.base.clock.HasField("deadline_ms"):
            self.base.clock.deadline_ms = 3_600_000
        if not self.base.name:
            self.base.name = self.name[:200]
        mode = self.base.clock.mode
        if mode not in (session_pb2.CLOCK_MODE_UNSPECIFIED, session_pb2.CLOCK_MODE_LOCKSTEP):
            raise ValueError("the envs play lockstep sessions: config.clock.mode must be "
                             "LOCKSTEP (or unset)")

    @staticmethod
    def _bodies(body):
        kinds = [body] if isinstance(body, str) else list(body)
        for kind in kinds:
            if kind not in BODIES:
                raise ValueError(f"body must be 'scoped' or 'enactive', not {kind!r}")
        return kinds

    @staticmethod
    def _valences(valences):
        out = dict(PAPER_VALENCES)
        if valences is None:
            return out
        if not isinstance(valences, Mapping):
            raise TypeError("valences must be a dict with keys step, bump, turn_left, turn_right")
        unknown = sorted(set(valences) - set(out))
        if unknown:
            raise ValueError(f"valences: unknown key(s) {', '.join(map(str, unknown))}; known: "
                             f"{', '.join(out)}")
        for key, value in valences.items():
            out[key] = check_float(f"valences[{key!r}]", value)
        return out

    def config(self, seed: int, agents: int) -> session_pb2.SessionConfig:
        config = session_pb2.SessionConfig()
        config.CopyFrom(self.base)
        config.seed = seed
        config.agents = agents
        config.clock.mode = session_pb2.CLOCK_MODE_LOCKSTEP
        return config

    def body(self, i: int) -> str:
        """The kind of body agent i plays (the list of bodies, repeated)."""
        return self.bodies[i % len(self.bodies)]

    def spec(self, kind: str):
        return body_spec(kind, scope=self.scope if kind == "scoped" else None)

    def valence(self, experiment: int, success: bool) -> float:
        if experiment == world_pb2.EXPERIMENT_TYPE_STEP:
            return self.valences["step" if success else "bump"]
        return self.valences[ACTIONS[experiment - 1]]


class ServerLink:
    """The server an env plays on: a umwelt.Client borrowed from the caller,
    a client of our own to "HOST:PORT", or (server=None) an EmbeddedServer
    this env starts and stops. close() ends what the env owns; twice is
    harmless."""

    def __init__(self, server, server_bin, timeout: float):
        self.embedded = None
        self._owns_client = True
        if isinstance(server, Client):
            self.client, self._owns_client = server, False
        elif server is None:
            self.embedded = EmbeddedServer(server_bin)
            try:
                self.client = Client(self.embedded.address, timeout=timeout)
            except BaseException:
                self.embedded.stop()
                raise
        elif isinstance(server, str):
            self.client = Client(server, timeout=timeout)
        else:
            raise TypeError(f"server must be None (an embedded server), 'HOST:PORT' or a "
                            f"umwelt.Client, not {type(server).__name__}")

    def alive(self) -> bool:
        return self.embedded is None or self.embedded.running()

    def raise_if_exited(self, error) -> None:
        """ServerExited (from `error`) when the embedded server has exited."""
        if not self.alive():
            server = self.embedded
            raise errors.ServerExited(
                error.call, f"the embedded umwelt-server (pid {server.pid}) exited with status "
                            f"{server.returncode}: {server.stderr_tail(600) or 'nothing on stderr'}"
            ) from error

    def maze_size(self, config) -> tuple:
        """(width, height) of the maze `config` makes, from a session made
        and closed at once."""
        created = self.client.create_session(config).session
        try:
            self.client.close_session(created.session_id)
        except errors.UmweltError:
            pass  # no admin token: it stays WAITING until the server reaps it
        return created.width, created.height

    def close(self) -> None:
        if self._owns_client:
            self.client.close()
        if self.embedded is not None:
            self.embedded.stop()


class ScopedCodec:
    """The observations of a scoped body: a Dict of "cells" (the cell kinds
    around the body, north up, (2r+1) x (2r+1) uint8 with r = floor(scope)
    (at most what the maze needs): 0 not perceived, 1 free, 2 wall, 3 food,
    4 another body; the body at the centre), "heading" (0 north, 1 east,
    2 south, 3 west) and "position" ((x, y), int64)."""

    def __init__(self, scope: float, width: int, height: int):
        self.radius = min(int(math.floor(scope)), max(width, height) - 1)
        self.side = 2 * self.radius + 1
        self._geometry = {}
        self.space = spaces.Dict({
            "cells": spaces.Box(0, 4, (self.side, self.side), np.uint8),
            "heading": spaces.Discrete(4),
            "position": spaces.Box(np.zeros(2, np.int64), np.array([width - 1, height - 1]),
                                   (2,), np.int64),
        })

    def batch(self, n: int) -> dict:
        return {"cells": np.zeros((n, self.side, self.side), np.uint8),
                "heading": np.zeros(n, np.int64), "position": np.zeros((n, 2), np.int64)}

    def single(self, percept) -> dict:
        out = self.batch(1)
        self.write(out, 0, percept)
        return {"cells": out["cells"][0], "heading": np.int64(out["heading"][0]),
                "position": out["position"][0]}

    def write(self, batch: dict, i: int, percept) -> None:
        cells = batch["cells"][i]
        cells.fill(0)
        px, py = percept.position.x, percept.position.y
        batch["heading"][i] = max(0, percept.heading - 1)
        batch["position"][i] = (px, py)
        r, side = self.radius, self.side
        packed = percept.packed
        if packed.width:
            box = np.frombuffer(packed.kinds, np.uint8).reshape(packed.height, packed.width)
            x0, y0 = packed.min_x - px + r, packed.min_y - py + r
            sx, sy = max(0, -x0), max(0, -y0)
            dx, dy = max(0, x0), max(0, y0)
            w = min(packed.width - sx, side - dx)
            h = min(packed.height - sy, side - dy)
            if w > 0 and h > 0:
                cells[dy:dy + h, dx:dx + w] = box[sy:sy + h, sx:sx + w]
            return
        for cell in percept.cells:  # a server without packed percepts
            x, y = cell.position.x - px + r, cell.position.y - py + r
            if 0 <= x < side and 0 <= y < side:
                cells[y, x] = cell.kind

    def write_results(self, batch: dict, indices, results) -> np.ndarray:
        """write() for rows `indices` (a list) of `results` (Results of
        scoped bodies), the packed boxes placed by one numpy assignment for
        all of them; returns the (success, status, experiment, reward) of
        each result as an (n, 4) float64 array."""
        rows = [(r.success, r.status, r.experiment, r.reward, p.position.x, p.position.y,
                 p.heading, k.min_x - p.position.x, k.min_y - p.position.y, k.width, k.height,
                 k.kinds)
                for r in results for p in (r.percept,) for k in (p.packed,)]
        if not rows:
            return np.zeros((0, 4))
        table = np.array([row[:11] for row in rows], np.float64)
        at = np.asarray(indices, np.int64)
        batch["heading"][at] = np.maximum(table[:, 6] - 1, 0)
        batch["position"][at] = table[:, 4:6]
        cells = batch["cells"]
        cells[at] = 0
        cache, make = self._geometry, self._box_geometry
        places = [cache.get(row[7:11]) or make(row[7:11]) for row in rows]
        if all(place is not None and place[1] for place in places):
            kinds = np.frombuffer(b"".join(row[11] for row in rows), np.uint8)
            targets = np.concatenate([place[0] for place in places])
            if kinds.size != targets.size:
                raise ValueError("a packed percept does not hold width x height bytes")
            sizes = [place[0].size for place in places]
            cells.reshape(len(cells), -1)[np.repeat(at, sizes), targets] = kinds
        else:  # a box not all inside the window, or cells not packed
            for i, result in zip(indices, results):
                self.write(batch, i, result.percept)
        return table[:, :4]

    def _box_geometry(self, key):
        """For a packed box whose north-west corner is (dx, dy) from the
        body, w x h: the flat window cells its bytes go to, and whether all
        of them fall inside the window (as they do when the server packs the
        perceived cells). Cached: a maze and a scope make few boxes."""
        dx, dy, w, h = key
        if w == 0:
            return None  # not packed
        ys, xs = np.divmod(np.arange(w * h), w)
        ty, tx = ys + dy + self.radius, xs + dx + self.radius
        inside = bool(((ty >= 0) & (ty < self.side) & (tx >= 0) & (tx < self.side)).all())
        self._geometry[key] = (ty * self.side + tx, inside)
        return self._geometry[key]


class EnactiveCodec:
    """The observations of an enactive body: Discrete(7), NOTHING_YET (0)
    after reset, then 1 + 2 * action + success (interaction())."""

    def __init__(self):
        self.space = spaces.Discrete(ENACTIVE_OBSERVATIONS)

    @staticmethod
    def batch(n: int):
        return np.zeros(n, np.int64)

    @staticmethod
    def value(result) -> int:
        return 1 + 2 * (result.experiment - 1) + int(result.success)


class Episode:
    """One session played by an env: made by the constructor (CreateSession
    with the seed, a Join per body, the tick stream when watching; or the
    JoinResponses of a session made already), ended by close() (the stream
    cancelled; when the session had not ended, CloseSession, or each
    agent's Leave where closing is refused; failures ignored). Owned by its
    env; call ready() before reading its view."""

    def __init__(self, link: ServerLink, settings: Settings, seed: int | None, names,
                 joins=None):
        self._link = link
        client = link.client
        if joins is None:
            joins = self._make(client, settings, seed, names)
        self.session_id = joins[0].session_id
        self.seats = [Seat(j) for j in joins]
        self.tick_limit = joins[0].tick_limit
        self.view = None
        self._watch = None
        if settings.watch:
            self.view = WorldView()
            self._watch = client.stream_ticks(self.session_id, wait=settings.wait)

    @staticmethod
    def _make(client, settings, seed, names) -> list:
        """A new session and the Joins of its agents; the session is closed
        again when a Join fails."""
        created = client.create_session(settings.config(seed, len(names))).session
        try:
            return [client.join(created.session_id, settings.spec(settings.body(i)), name=name)
                    for i, name in enumerate(names)]
        except errors.UmweltError:
            try:
                client.close_session(created.session_id)
            except errors.UmweltError:
                pass
            raise

    def ready(self) -> "Episode":
        """Reads the tick stream's first keyframe (when watching)."""
        if self._watch is not None:
            self._read_until(lambda: self.view.synced)
        return self

    def _read_until(self, done) -> None:
        while not done():
            message = self._watch.read()
            if message is None:
                raise errors.UmweltError("StreamTicks", grpc.StatusCode.UNKNOWN,
                                         f"the tick stream of {self.session_id} ended early")
            self.view.apply(message)

    def sync(self, tick: int) -> None:
        """Reads the tick stream until tick `tick` has been applied."""
        if self._watch is not None:
            self._read_until(lambda: self.view.tick > tick)

    @property
    def state_hash(self):
        """The server's hash of the current state (np.uint64), or None."""
        return None if self.view is None else np.uint64(self.view.state_hash)

    def food(self, agent_id: str):
        """Food eaten so far by `agent_id`, or None when not watching."""
        body = None if self.view is None else self.view.body(agent_id)
        return None if body is None else int(body.score.food)

    def close(self) -> None:
        if self._watch is not None:
            self._watch.close()
            self._watch = None
        if all(seat.status in _ENDED for seat in self.seats) or not self._link.alive():
            return
        client = self._link.client
        try:
            client.close_session(self.session_id)
            return
        except errors.UmweltError:
            pass  # a server with an admin token we lack: leave instead
        for seat in self.seats:
            try:
                client.leave(seat.session_id, seat.agent_id, seat.token)
            except errors.UmweltError:
                pass


def open_episodes(link: ServerLink, settings: Settings, seeds, name: str) -> list:
    """One single-agent Episode per world seed, the CreateSession, Join and
    StreamTicks calls of all in flight together."""
    client = link.client
    created = client.create_sessions([settings.config(seed, 1) for seed in seeds])
    ids = [c.session.session_id for c in created]
    try:
        joins = client.join_all(ids, settings.spec(settings.body(0)), name=name)
    except errors.UmweltError:
        for session_id in ids:
            try:
                client.close_session(session_id)
            except errors.UmweltError:
                pass
        raise
    episodes = [Episode(link, settings, None, [name], joins=[j]) for j in joins]
    return [e.ready() for e in episodes]
