"""Gymnasium and PettingZoo environments over Umwelt sessions (docs/python.md).

- UmweltEnv: one body in one session (gymnasium.Env, Gymnasium 1.x).
- UmweltVectorEnv: N sessions stepped by ONE ExperimentStream request per
  step (gymnasium.vector.VectorEnv, next-step autoreset).
- ParallelEnv: several agents in one lockstep session (pettingzoo's
  parallel API).

Gymnasium and PettingZoo are optional: where importable the envs subclass
their classes and use gymnasium.spaces; where not, the same interface with
umwelt.spaces. With Gymnasium, UmweltEnv is registered as "umwelt/Maze-v0"
(gymnasium.make("umwelt/Maze-v0", body="enactive", ...)).
"""

from umwelt.envs._common import (ACTIONS, ENACTIVE_OBSERVATIONS, NOTHING_YET, PAPER_VALENCES,
                                 interaction)
from umwelt.envs._compat import HAVE_GYMNASIUM, HAVE_PETTINGZOO, AutoresetMode
from umwelt.envs.parallel import ParallelEnv
from umwelt.envs.single import UmweltEnv
from umwelt.envs.vector import UmweltVectorEnv

__all__ = ["UmweltEnv", "UmweltVectorEnv", "ParallelEnv", "ACTIONS", "ENACTIVE_OBSERVATIONS", "NOTHING_YET", "PAPER_VALENCES",
           "interaction", "AutoresetMode", "HAVE_GYMNASIUM", "HAVE_PETTINGZOO"]

if HAVE_GYMNASIUM:
    import gymnasium as _gymnasium

    if "umwelt/Maze-v0" not in _gymnasium.registry:
        _gymnasium.register(id="umwelt/Maze-v0", entry_point="umwelt.envs:UmweltEnv",
                            nondeterministic=False)
