"""UmweltVectorEnv: N single-agent sessions stepped by one request per step."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from umwelt import errors
from umwelt.agent import CLOSED, TRUNCATED, AgentGroup
from umwelt.config import check_int
from umwelt.envs import _common
from umwelt.envs._compat import AutoresetMode, VectorEnv, batch_space, np_random, spaces

_ENDED = (TRUNCATED, CLOSED)


def _info(values: dict, n: int, mask=None) -> dict:
    """Gymnasium's vector info: each key's array and a "_key" mask."""
    out = {}
    full = np.ones(n, np.bool_) if mask is None else mask
    for key, array in values.items():
        out[key] = array
        out["_" + key] = full.copy()
    return out


class UmweltVectorEnv(VectorEnv):
    """A Gymnasium vector env of `num_envs` sessions, one body each, that
    steps all of them with ONE ExperimentStream request carrying one
    experiment per session (EnvPool's pattern): numpy arrays in and out.

    Gymnasium 1.x VectorEnv semantics: num_envs, single_observation_space
    and single_action_space (those of UmweltEnv with the same options),
    observation_space and action_space batched (MultiDiscrete([3] * N)),
    and next-step autoreset (metadata["autoreset_mode"] ==
    AutoresetMode.NEXT_STEP): the step after an env's episode ended resets
    it (a new session; its action is ignored, reward 0, terminated and
    truncated False). reset(seed=s) gives env i the world seed s + i (or
    seeds from a list); autoresets draw from each env's own np_random, as
    UmweltEnv.reset() does, so a vector env of 1 plays what UmweltEnv plays.
    options={"reset_mask": mask} resets only the envs of a bool mask.
    infos: "tick", "success", and with state_hash=True (off by default: it
    takes a tick stream per session) "state_hash" (np.uint64) and "food",
    each with its "_key" mask.

    The env owns its sessions, its stream and an embedded server (server
    None); close() ends them, twice is harmless. Not thread-safe.
    """

    metadata = {"render_modes": ["ansi"], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 8, server=None, *, body: str = "scoped",
                 scope: float = 4.0, maze: str | None = None, ticks: int | None = None, config=None,
                 intrinsic_reward: bool = False, valences=None, state_hash: bool = False,
                 render_mode: str | None = None, deadline_ms: int | None = None,
                 name: str = "gymnasium UmweltVectorEnv", timeout: float = 10.0,
                 wait: float = 60.0, reconnects: int = 3, server_bin=None):
        self.num_envs = check_int("num_envs", num_envs, 1, 1 << 20)
        if not isinstance(body, str):
            raise TypeError(f"body must be 'scoped' or 'enactive', not {body!r}")
        self.settings = _common.Settings(
            body=body, scope=scope if body == "scoped" else None, maze=maze, ticks=ticks,
            config=config, intrinsic_reward=intrinsic_reward, valences=valences,
            state_hash=state_hash, render_mode=render_mode, deadline_ms=deadline_ms, name=name,
            timeout=timeout, wait=wait, reconnects=reconnects)
        self.render_mode = render_mode
        self.closed = False
        self._episodes = [None] * self.num_envs
        self._group = None
        self._link = _common.ServerLink(server, server_bin, self.settings.timeout)
        try:
            width, height = self._link.maze_size(self.settings.config(0, 1))
        except BaseException:
            self._link.close()
            raise
        self._scoped = body == "scoped"
        self._codec = (_common.ScopedCodec(self.settings.scope, width, height) if self._scoped
                       else _common.EnactiveCodec())
        self.single_observation_space = self._codec.space
        self.single_action_space = spaces.Discrete(3)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        # Every step is one ExperimentStream request, of one agent too.
        self._group = AgentGroup(self._link.client, wait=self.settings.wait,
                                 reconnects=self.settings.reconnects, alive=self._link.alive,
                                 transport="stream")
        self._rngs = [None] * self.num_envs
        self._obs = self._codec.batch(self.num_envs)
        self._rewards = np.zeros(self.num_envs, np.float64)
        self._autoreset = np.zeros(self.num_envs, np.bool_)
        self._playing = False

    @property
    def client(self):
        """The umwelt.Client this env plays through (borrowed)."""
        return self._link.client

    @property
    def session_ids(self) -> list:
        """The current session of each env (None before reset())."""
        return [None if e is None else e.session_id for e in self._episodes]

    # --- reset ------------------------------------------------------------

    def _seeds(self, seed) -> list:
        if seed is None:
            return [None] * self.num_envs
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            first = _common.check_seed(seed)
            return [_common.check_seed(first + i) for i in range(self.num_envs)]
        if isinstance(seed, Sequence) and not isinstance(seed, str):
            if len(seed) != self.num_envs:
                raise ValueError(f"seed: {len(seed)} seeds for {self.num_envs} envs")
            return [_common.check_seed(s) for s in seed]
        raise TypeError(f"seed must be None, an integer or a list of {self.num_envs} seeds")

    def _reset_mask(self, options):
        _common.check_options(options)
        if options is None or "reset_mask" not in options:
            return np.ones(self.num_envs, np.bool_)
        mask = options["reset_mask"]
        if not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_
                and mask.shape == (self.num_envs,) and mask.any()):
            raise ValueError(f"options['reset_mask'] must be a numpy bool array of shape "
                             f"({self.num_envs},) with at least one True")
        return mask

    def _world_seed(self, i: int, seed) -> int:
        if seed is not None:
            self._rngs[i], _ = np_random(seed)
            return seed
        if self._rngs[i] is None:
            self._rngs[i], _ = np_random()
        return _common.draw_world_seed(self._rngs[i])

    def _restart(self, indices) -> None:
        """New sessions for the envs at `indices` (their world seeds drawn
        already into self._pending_seeds)."""
        for i in indices:
            if self._episodes[i] is not None:
                self._episodes[i].close()
                self._episodes[i] = None
        seeds = [self._pending_seeds[i] for i in indices]
        try:
            opened = _common.open_episodes(self._link, self.settings, seeds,
                                           self.settings.name[:200])
        except BaseException:
            self._playing = False  # some envs have no session: reset() them all
            raise
        for i, episode in zip(indices, opened):
            self._episodes[i] = episode
            if self._playing:
                self._group.replace(i, episode.seats[0])
            self._write_start(i, episode)
        if not self._playing:  # the first reset: every env, in order
            self._group.seats = [e.seats[0] for e in self._episodes]

    def _write_start(self, i: int, episode) -> None:
        if self._scoped:
            self._codec.write(self._obs, i, episode.seats[0].join.percept)
        else:
            self._obs[i] = _common.NOTHING_YET

    def reset(self, *, seed=None, options=None):
        """Resets every env (or those of options["reset_mask"]); (observations, infos)."""
        self._check_open()
        mask = self._reset_mask(options)
        seeds = self._seeds(seed)
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            super().reset(seed=int(seed))
        indices = [int(i) for i in np.flatnonzero(mask)]
        self._pending_seeds = {i: self._world_seed(i, seeds[i]) for i in indices}
        if not self._playing and len(indices) < self.num_envs:
            raise RuntimeError("the first reset() (and the one after a failed reset) must "
                               "reset every env: no reset_mask")
        self._restart(indices)
        self._playing = True
        self._autoreset[indices] = False
        return self._copy_obs(), self._start_infos(mask)

    def _start_infos(self, mask) -> dict:
        values = {"tick": np.array([0 if e is None else e.seats[0].tick for e in self._episodes],
                                   np.int64)}
        if self.settings.state_hash:
            values["state_hash"] = self._hashes()
        return _info(values, self.num_envs, mask.copy())

    def _hashes(self):
        return np.array([0 if e is None else e.state_hash for e in self._episodes], np.uint64)

    # --- step -------------------------------------------------------------

    def _check_actions(self, actions) -> np.ndarray:
        array = np.asarray(actions)
        if array.shape != (self.num_envs,):
            raise ValueError(f"actions must have shape ({self.num_envs},), not {array.shape}")
        if not np.issubdtype(array.dtype, np.integer):
            raise TypeError(f"actions must be integers 0 (step), 1 (turn_left), 2 "
                            f"(turn_right), not of dtype {array.dtype}")
        bad = np.flatnonzero((array < 0) | (array > 2))
        if bad.size:
            raise ValueError(f"actions must be 0 (step), 1 (turn_left) or 2 (turn_right): "
                             f"env {bad[0]} has {array[bad[0]]}")
        return array

    def step(self, actions):
        """One tick of every env, one request for all; (observations,
        rewards, terminations, truncations, infos)."""
        self._check_open()
        actions = self._check_actions(actions)
        if not self._playing:
            raise RuntimeError("call reset() before step()")
        n = self.num_envs
        truncations = np.zeros(n, np.bool_)
        self._rewards.fill(0.0)
        success = np.zeros(n, np.bool_)
        restarting = [int(i) for i in np.flatnonzero(self._autoreset)]
        playing = np.flatnonzero(~self._autoreset)
        if restarting:
            self._pending_seeds = {i: self._world_seed(i, None) for i in restarting}
            self._restart(restarting)
        if playing.size:
            self._play(actions, playing, truncations, success)
        self._autoreset = truncations.copy()
        stepped = ~np.isin(np.arange(n), restarting)
        values = {"tick": self._ticks(stepped), "success": success}
        masks = {"success": stepped}
        if self.settings.state_hash:
            values["state_hash"] = self._hashes()
            values["food"] = np.array([e.food(e.seats[0].agent_id) for e in self._episodes],
                                      np.int64)
            masks["food"] = stepped
        infos = _info(values, n)
        for key, mask in masks.items():
            infos["_" + key] = mask.copy()
        return (self._copy_obs(), self._rewards.copy(), np.zeros(n, np.bool_), truncations,
                infos)

    def _ticks(self, stepped) -> np.ndarray:
        # After a step: the tick just resolved; after a restart: the open tick (0).
        return np.array([s.tick - 1 if stepped[i] else s.tick
                         for i, s in enumerate(self._group.seats)], np.int64)

    def _play(self, actions, playing, truncations, success) -> None:
        everyone = playing.size == self.num_envs
        kinds = (actions[playing] + 1).tolist()
        try:
            results = self._group.step(kinds, None if everyone else playing.tolist())
        except errors.Unavailable as error:
            self._link.raise_if_exited(error)
            raise
        rows = playing.tolist()
        if self._scoped:
            table = self._codec.write_results(self._obs, rows, results)
            self._rewards[playing] = table[:, 3]
        else:
            table = np.array([(r.success, r.status, r.experiment) for r in results],
                             np.float64).reshape(len(results), 3)
            self._obs[playing] = 1 + 2 * (table[:, 2].astype(np.int64) - 1) + table[:, 0]
            if self.settings.intrinsic_reward:
                self._rewards[playing] = [self.settings.valence(r.experiment, r.success)
                                          for r in results]
        success[playing] = table[:, 0] != 0
        truncations[playing] = np.isin(table[:, 1], _ENDED)
        if self.settings.watch:
            for i, result in zip(rows, results):
                self._episodes[i].sync(result.tick)

    def _copy_obs(self):
        if self._scoped:
            return {key: array.copy() for key, array in self._obs.items()}
        return self._obs.copy()

    # --- the rest ---------------------------------------------------------

    def render(self):
        """A tuple of the frames of every env (render_mode="ansi"), else None."""
        if self.render_mode != "ansi" or not self._playing:
            return None
        return tuple(e.view.render(tick_limit=e.tick_limit) for e in self._episodes)

    def _check_open(self) -> None:
        if self.closed:
            raise RuntimeError("the env is closed")

    def close_extras(self, **kwargs) -> None:
        """Ends the sessions, the stream and an embedded server."""
        try:
            if self._link.alive():
                for episode in self._episodes:
                    if episode is not None:
                        episode.close()
        finally:
            self._episodes = [None] * self.num_envs
            if self._group is not None:
                self._group.close()
            self._link.close()

    def close(self, **kwargs) -> None:
        """Closes the env; harmless twice."""
        if self.closed:
            return
        self.close_extras(**kwargs)
        self.closed = True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __del__(self):
        link = getattr(self, "_link", None)
        if link is not None and not getattr(self, "closed", True):
            self.closed = True
            link.close()

    def __repr__(self):
        return f"UmweltVectorEnv(num_envs={self.num_envs})"
