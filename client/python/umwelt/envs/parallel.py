"""ParallelEnv: several agents in one lockstep session, PettingZoo's parallel API."""

from __future__ import annotations

import numpy as np

from umwelt import errors
from umwelt.agent import CLOSED, TRUNCATED, AgentGroup
from umwelt.config import check_int
from umwelt.envs import _common
from umwelt.envs._compat import ParallelBase, np_random, spaces

_ENDED = (TRUNCATED, CLOSED)


class ParallelEnv(ParallelBase):
    """A PettingZoo parallel env: `num_agents` agents (default 2) in ONE
    lockstep session of the paper's maze, each a body of its own ("scoped",
    scope 4, by default; `body` may list a kind per agent).

    possible_agents: "agent-1", "agent-2", … (the server's ids, in join
    order). observation_space(agent) and action_space(agent) are those of
    UmweltEnv for that agent's body (the same object at every call).
    reset(seed, options) -> (observations, infos); step(actions) takes an
    action for every live agent and sends all of them in one
    ExperimentStream request (the tick resolves when all have arrived) ->
    (observations, rewards, terminations, truncations, infos), dicts by
    agent. The session's tick limit truncates every agent at once; agents
    is empty after that step. infos hold "tick", "success" and, with
    state_hash (default on), "state_hash" (np.uint64) and "food".
    render_mode="ansi": render() returns the frame `umwelt watch` draws.

    server: None (an embedded server), "HOST:PORT" or a umwelt.Client
    (borrowed). The env owns its session, stream and embedded server;
    close() ends them, twice is harmless. Not thread-safe.
    """

    metadata = {"name": "umwelt_parallel_v0", "render_modes": ["ansi"], "render_fps": 4,
                "is_parallelizable": True}

    def __init__(self, server=None, *, num_agents: int = 2, body="scoped", scope: float = 4.0,
                 maze: str | None = None, ticks: int | None = None, config=None,
                 intrinsic_reward: bool = False, valences=None, state_hash: bool = True,
                 render_mode: str | None = None, deadline_ms: int | None = None,
                 name: str = "pettingzoo ParallelEnv", timeout: float = 10.0, wait: float = 60.0,
                 reconnects: int = 3, server_bin=None):
        count = check_int("num_agents", num_agents, 1, 4096)
        kinds = [body] * count if isinstance(body, str) else list(body)
        if len(kinds) != count:
            raise ValueError(f"body: {len(kinds)} kinds of body for {count} agents")
        self.settings = _common.Settings(
            body=kinds, scope=scope if "scoped" in kinds else None, maze=maze, ticks=ticks,
            config=config, intrinsic_reward=intrinsic_reward, valences=valences,
            state_hash=state_hash, render_mode=render_mode, deadline_ms=deadline_ms, name=name,
            timeout=timeout, wait=wait, reconnects=reconnects)
        self.render_mode = render_mode
        self.possible_agents = [f"agent-{i + 1}" for i in range(count)]
        self.agents = []
        self._kinds = dict(zip(self.possible_agents, kinds))
        self._episode = None
        self._group = None
        self._closed = False
        self._link = _common.ServerLink(server, server_bin, self.settings.timeout)
        try:
            width, height = self._link.maze_size(self.settings.config(0, count))
        except BaseException:
            self._link.close()
            raise
        self._codecs = {a: (_common.ScopedCodec(self.settings.scope, width, height)
                            if k == "scoped" else _common.EnactiveCodec())
                        for a, k in self._kinds.items()}
        self.observation_spaces = {a: c.space for a, c in self._codecs.items()}
        self.action_spaces = {a: spaces.Discrete(3) for a in self.possible_agents}
        # Every step is one ExperimentStream request, of one agent too.
        self._group = AgentGroup(self._link.client, wait=self.settings.wait,
                                 reconnects=self.settings.reconnects, alive=self._link.alive,
                                 transport="stream")
        self._np_random = None

    def observation_space(self, agent):
        """The observation space of `agent` (the same object every time)."""
        return self.observation_spaces[agent]

    def action_space(self, agent):
        """Discrete(3): 0 step, 1 turn_left, 2 turn_right (the same object)."""
        return self.action_spaces[agent]

    @property
    def client(self):
        """The umwelt.Client this env plays through (borrowed)."""
        return self._link.client

    @property
    def session_id(self):
        return None if self._episode is None else self._episode.session_id

    def reset(self, seed: int | None = None, options: dict | None = None):
        """A new session of every agent (world seed `seed`, else one drawn
        from the env's generator); (observations, infos)."""
        self._check_open()
        _common.check_options(options)
        seed = _common.check_seed(seed)
        if seed is not None or self._np_random is None:
            self._np_random, _ = np_random(seed)
        world_seed = seed if seed is not None else _common.draw_world_seed(self._np_random)
        if self._episode is not None:
            self._episode.close()
            self._episode = None
        names = [f"{self.settings.name[:180]} {a}" for a in self.possible_agents]
        self._episode = _common.Episode(self._link, self.settings, world_seed, names).ready()
        self._seats = dict(zip(self.possible_agents, self._episode.seats))
        self._group.seats = self._episode.seats
        self.agents = list(self.possible_agents)
        observations = {a: self._start(a) for a in self.agents}
        infos = {a: self._info(int(s.tick)) for a, s in self._seats.items()}
        return observations, infos

    def _start(self, agent):
        if self._kinds[agent] == "scoped":
            return self._codecs[agent].single(self._seats[agent].join.percept)
        return np.int64(_common.NOTHING_YET)

    def _info(self, tick: int, result=None, agent=None) -> dict:
        info = {"tick": tick}
        if result is not None:
            info["success"] = bool(result.success)
        if self.settings.state_hash:
            info["state_hash"] = self._episode.state_hash
            if agent is not None:
                info["food"] = self._episode.food(self._seats[agent].agent_id)
        return info

    def _check_actions(self, actions) -> list:
        if not isinstance(actions, dict):
            raise TypeError(f"actions must be a dict of an action per agent, not "
                            f"{type(actions).__name__}")
        missing = [a for a in self.agents if a not in actions]
        unknown = [a for a in actions if a not in self.agents]
        if missing or unknown:
            raise ValueError(f"actions must hold one action for each of {self.agents}: "
                             + "; ".join(x for x in (
                                 f"missing {missing}" if missing else "",
                                 f"not live {unknown}" if unknown else "") if x))
        return [_common.check_action(actions[a], f"actions[{a!r}]") for a in self.agents]

    def step(self, actions):
        """One tick of every live agent, all experiments in one request."""
        self._check_open()
        if self._episode is None:
            raise RuntimeError("call reset() before step()")
        if not self.agents:
            raise RuntimeError("every agent is done (truncated); call reset()")
        chosen = self._check_actions(actions)
        try:
            results = self._group.step([c + 1 for c in chosen])
        except errors.Unavailable as error:
            self._link.raise_if_exited(error)
            raise
        self._episode.sync(max(r.tick for r in results))
        out = ({}, {}, {}, {}, {})
        for agent, result in zip(self.agents, results):
            self._record(agent, result, out)
        self.agents = [a for a in self.agents if not out[3][a]]
        return out

    def _record(self, agent, result, out) -> None:
        observations, rewards, terminations, truncations, infos = out
        if self._kinds[agent] == "scoped":
            observations[agent] = self._codecs[agent].single(result.percept)
            rewards[agent] = float(result.reward)
        else:
            observations[agent] = np.int64(_common.EnactiveCodec.value(result))
            rewards[agent] = (float(self.settings.valence(result.experiment, result.success))
                              if self.settings.intrinsic_reward else 0.0)
        terminations[agent] = False
        truncations[agent] = result.status in _ENDED
        infos[agent] = self._info(int(result.tick), result, agent)

    def render(self):
        """The frame of the current state (render_mode="ansi"), else None."""
        if self.render_mode != "ansi" or self._episode is None:
            return None
        return self._episode.view.render(tick_limit=self._episode.tick_limit)

    def state(self):
        """The state of the whole maze as the watch view holds it: an (H, W)
        uint8 array of cell kinds (1 free, 2 wall, 3 food, 4 a body)."""
        if self._episode is None or self._episode.view is None:
            raise RuntimeError("state() needs a reset() env with state_hash=True or "
                               "render_mode='ansi' (the tick stream)")
        view = self._episode.view
        grid = np.ones((view.height, view.width), np.uint8)
        for y in range(view.height):
            for x in range(view.width):
                if view.is_wall(x, y):
                    grid[y, x] = 2
        for x, y in view.food:
            grid[y, x] = 3
        for body in view.bodies:
            if body.active:
                grid[body.y, body.x] = 4
        return grid

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("the env is closed")

    def close(self) -> None:
        """Ends the session, the stream and an embedded server; harmless twice."""
        if self._closed:
            return
        self._closed = True
        try:
            if self._episode is not None and self._link.alive():
                self._episode.close()
        finally:
            self._episode = None
            self.agents = []
            if self._group is not None:
                self._group.close()
            self._link.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __del__(self):
        link = getattr(self, "_link", None)
        if link is not None and not getattr(self, "_closed", True):
            self._closed = True
            link.close()
