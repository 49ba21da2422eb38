"""UmweltEnv: one body in one lockstep session, with Gymnasium 1.x semantics."""

from __future__ import annotations

import numpy as np

from umwelt import errors
from umwelt.agent import CLOSED, TRUNCATED, AgentGroup, status_name
from umwelt.envs import _common
from umwelt.envs._compat import Env, spaces


class UmweltEnv(Env):
    """A Gymnasium environment: one body in the maze of an Umwelt session.

    UmweltEnv() plays the paper's maze (builtin "paper-8x10", 1000 ticks)
    with a scoped body of scope 4 on an embedded umwelt-server of its own.

    Actions: Discrete(3), 0 step, 1 turn_left, 2 turn_right. Observations:
    a scoped body sees a Dict of "cells" (cell kinds within its scope, north
    up, the body at the centre: 0 not perceived, 1 free, 2 wall, 3 food,
    4 another body), "heading" (0 N, 1 E, 2 S, 3 W) and "position" (x, y),
    and receives the session's reward; an enactive body sees only the
    result of its experiment, Discrete(7) (0 after reset, then
    1 + 2 * action + success; umwelt.envs.interaction() decodes it) and
    receives 0, or with intrinsic_reward=True the valence of what it enacted
    (the paper's: step +10, bump -1, either turn -0.3; `valences` changes
    them). The session's tick limit ends an episode as truncated=True
    (terminated is always False). reset(seed=s) makes a new session with
    world seed s: the same seed gives the same observations, rewards and
    state hashes (info["state_hash"], np.uint64, the server's hash of the
    state after the tick; state_hash=False saves the tick stream it needs). reset()
    without a seed draws the world seed from np_random. info also holds
    "tick" and, after a step, "success" and "food" (eaten so far).
    render_mode="ansi": render() returns the frame `umwelt watch` draws.

    The session: maze (a built-in name or maze text), ticks (its tick
    limit) and deadline_ms (the lockstep deadline, which a learner's pause
    between steps must not pass) default to config's, else "paper-8x10",
    1000 and an hour; config (a SessionConfig or its JSON dict) sets the
    rest, with a lockstep clock; the env sets the seed and the agents.

    server: None (start an embedded server; server_bin or UMWELT_SERVER_BIN
    name its binary), "HOST:PORT", or a umwelt.Client (borrowed). The env
    owns its session, its stream and an embedded server; close() ends them
    (twice is harmless). Not thread-safe: one thread uses an env.
    """

    metadata = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(self, server=None, *, body: str = "scoped", scope: float = 4.0,
                 maze: str | None = None, ticks: int | None = None, config=None,
                 intrinsic_reward: bool = False, valences=None, state_hash: bool = True,
                 render_mode: str | None = None, deadline_ms: int | None = None,
                 name: str = "gymnasium UmweltEnv", timeout: float = 10.0, wait: float = 60.0,
                 reconnects: int = 3, server_bin=None):
        if not isinstance(body, str):
            raise TypeError(f"body must be 'scoped' or 'enactive', not {body!r}")
        self.settings = _common.Settings(
            body=body, scope=scope if body == "scoped" else None, maze=maze, ticks=ticks,
            config=config, intrinsic_reward=intrinsic_reward, valences=valences,
            state_hash=state_hash, render_mode=render_mode, deadline_ms=deadline_ms, name=name,
            timeout=timeout, wait=wait, reconnects=reconnects)
        self.render_mode = render_mode
        self._episode = None
        self._group = None
        self._closed = False
        self._link = _common.ServerLink(server, server_bin, self.settings.timeout)
        try:
            width, height = self._link.maze_size(self.settings.config(0, 1))
        except BaseException:
            self._link.close()
            raise
        self._scoped = body == "scoped"
        self._codec = (_common.ScopedCodec(self.settings.scope, width, height) if self._scoped
                       else _common.EnactiveCodec())
        self.observation_space = self._codec.space
        self.action_space = spaces.Discrete(3)
        self._group = AgentGroup(self._link.client, wait=self.settings.wait,
                                 reconnects=self.settings.reconnects, alive=self._link.alive)
        self._ended = True

    @property
    def client(self):
        """The umwelt.Client this env plays through (borrowed)."""
        return self._link.client

    @property
    def session_id(self):
        """The id of the current episode's session, or None before reset()."""
        return None if self._episode is None else self._episode.session_id

    @property
    def server_address(self) -> str:
        return self._link.client.target

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """A new session (world seed `seed`, else one drawn from np_random);
        (observation, info)."""
        self._check_open()
        _common.check_options(options)
        seed = _common.check_seed(seed)
        super().reset(seed=seed)
        world_seed = seed if seed is not None else _common.draw_world_seed(self.np_random)
        self._end_episode()
        self._episode = _common.Episode(self._link, self.settings, world_seed,
                                        [self.settings.name[:200]]).ready()
        seat = self._episode.seats[0]
        self._group.seats = [seat]
        self._ended = False
        info = {"tick": int(seat.tick)}
        if self.settings.state_hash:
            info["state_hash"] = self._episode.state_hash
        if self._scoped:
            return self._codec.single(seat.join.percept), info
        return np.int64(_common.NOTHING_YET), info

    def step(self, action):
        """(observation, reward, terminated, truncated, info) of one tick."""
        self._check_open()
        action = _common.check_action(action)
        if self._episode is None:
            raise RuntimeError("call reset() before step()")
        if self._ended:
            raise RuntimeError("the episode has ended (truncated); call reset()")
        result = self._play(action)
        truncated = result.status in (TRUNCATED, CLOSED)
        self._ended = truncated
        self._episode.sync(result.tick)
        info = {"tick": int(result.tick), "success": bool(result.success)}
        if self.settings.state_hash:
            info["state_hash"] = self._episode.state_hash
            info["food"] = self._episode.food(self._episode.seats[0].agent_id)
        if result.status == CLOSED:
            info["status"] = status_name(CLOSED)
        if self._scoped:
            return (self._codec.single(result.percept), float(result.reward), False, truncated,
                    info)
        reward = (self.settings.valence(result.experiment, result.success)
                  if self.settings.intrinsic_reward else 0.0)
        return np.int64(self._codec.value(result)), float(reward), False, truncated, info

    def _play(self, action: int):
        try:
            return self._group.step([action + 1])[0]
        except errors.SessionEnded:
            self._ended = True  # closed under us (CloseSession by someone else)
            raise
        except errors.Unavailable as error:
            self._link.raise_if_exited(error)
            raise

    def render(self):
        """The frame of the current state (render_mode="ansi"), else None."""
        if self.render_mode != "ansi" or self._episode is None:
            return None
        return self._episode.view.render(tick_limit=self._episode.tick_limit)

    def _end_episode(self) -> None:
        if self._episode is not None:
            self._episode.close()
            self._episode = None

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("the env is closed")

    def close(self) -> None:
        """Ends the session, the stream and an embedded server; harmless
        twice."""
        if self._closed:
            return
        self._closed = True
        try:
            if self._link.alive():
                self._end_episode()
        finally:
            if self._group is not None:
                self._group.close()
            self._link.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __del__(self):
        # An env dropped without close(): stop what it started, no calls.
        link = getattr(self, "_link", None)
        if link is not None and not getattr(self, "_closed", True):
            self._closed = True
            link.close()
