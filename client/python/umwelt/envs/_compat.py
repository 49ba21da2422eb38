"""Gymnasium and PettingZoo where importable, small stand-ins where not.

Neither is a Debian package and the project does not depend on them. With
Gymnasium the envs subclass gymnasium.Env and gymnasium.vector.VectorEnv
and use gymnasium.spaces; with PettingZoo the parallel env subclasses
pettingzoo.ParallelEnv. Without them the same interface stands on the base
classes below and umwelt.spaces.
"""

from __future__ import annotations

import enum

import numpy as np

try:
    import gymnasium as _gymnasium
    from gymnasium import spaces
    from gymnasium.vector.utils import batch_space

    Env = _gymnasium.Env
    VectorEnv = _gymnasium.vector.VectorEnv
    HAVE_GYMNASIUM = True
except ImportError:
    _gymnasium = None
    from umwelt import spaces
    from umwelt.spaces import batch_space

    HAVE_GYMNASIUM = False

try:
    from pettingzoo import ParallelEnv as ParallelBase

    HAVE_PETTINGZOO = True
except ImportError:
    ParallelBase = None
    HAVE_PETTINGZOO = False

__all__ = ["Env", "VectorEnv", "ParallelBase", "spaces", "batch_space", "AutoresetMode",
           "np_random", "HAVE_GYMNASIUM", "HAVE_PETTINGZOO"]


def np_random(seed: int | None = None):
    """(generator, seed) as gymnasium.utils.seeding.np_random makes them, so
    that the same seed gives the same draws with or without Gymnasium."""
    sequence = np.random.SeedSequence(seed)
    return np.random.Generator(np.random.PCG64(sequence)), sequence.entropy


if _gymnasium is not None and hasattr(_gymnasium.vector, "AutoresetMode"):
    AutoresetMode = _gymnasium.vector.AutoresetMode
else:
    class AutoresetMode(enum.Enum):
        """Gymnasium's autoreset modes (gymnasium.vector.AutoresetMode)."""
        NEXT_STEP = "NextStep"
        SAME_STEP = "SameStep"
        DISABLED = "Disabled"


if _gymnasium is None:
    class Env:  # pylint: disable=too-few-public-methods
        """gymnasium.Env's interface: metadata, render_mode, spec, np_random
        (seeded by reset(seed=...)), unwrapped, close(), `with`."""

        metadata = {"render_modes": []}
        render_mode = None
        spec = None
        _np_random = None
        _np_random_seed = None

        def reset(self, *, seed=None, options=None):  # pylint: disable=unused-argument
            if seed is not None:
                self._np_random, self._np_random_seed = np_random(seed)

        @property
        def np_random(self) -> np.random.Generator:
            if self._np_random is None:
                self._np_random, self._np_random_seed = np_random()
            return self._np_random

        @property
        def np_random_seed(self):
            if self._np_random_seed is None:
                self._np_random, self._np_random_seed = np_random()
            return self._np_random_seed

        @property
        def unwrapped(self):
            return self

        def close(self):
            pass

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.close()
            return False

    class VectorEnv:  # pylint: disable=too-few-public-methods
        """gymnasium.vector.VectorEnv's interface: num_envs, the single and
        batched spaces, metadata, np_random, close() once, unwrapped."""

        metadata = {}
        spec = None
        render_mode = None
        closed = False
        _np_random = None
        _np_random_seed = None

        def reset(self, *, seed=None, options=None):  # pylint: disable=unused-argument
            if seed is not None:
                self._np_random, self._np_random_seed = np_random(seed)

        @property
        def np_random(self) -> np.random.Generator:
            if self._np_random is None:
                self._np_random, self._np_random_seed = np_random()
            return self._np_random

        def close(self, **kwargs):
            if self.closed:
                return
            self.close_extras(**kwargs)
            self.closed = True

        def close_extras(self, **kwargs):
            pass

        @property
        def unwrapped(self):
            return self

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.close()
            return False

if ParallelBase is None:
    class ParallelBase:  # pylint: disable=too-few-public-methods
        """pettingzoo.ParallelEnv's interface: metadata, agents,
        possible_agents, observation_space(agent), action_space(agent),
        num_agents, max_num_agents, unwrapped."""

        metadata = {}
        agents = []
        possible_agents = []

        def observation_space(self, agent):
            return self.observation_spaces[agent]

        def action_space(self, agent):
            return self.action_spaces[agent]

        @property
        def num_agents(self) -> int:
            return len(self.agents)

        @property
        def max_num_agents(self) -> int:
            return len(self.possible_agents)

        @property
        def unwrapped(self):
            return self

        def __str__(self):
            return self.metadata.get("name", self.__class__.__name__)
