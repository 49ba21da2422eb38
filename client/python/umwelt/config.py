"""Session configs and body specs from keyword arguments, checked here so
that a bad value is named before anything is sent.

    config = umwelt.session_config(ticks=300, seed=7, agents=2, clock="lockstep")
    body = umwelt.body_spec("scoped", scope=4)

Unset arguments leave the field unset: the server fills in the paper's
defaults (proto/umwelt/v1/session.proto).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping

from google.protobuf import json_format

from umwelt._proto import session_pb2, world_pb2

__all__ = ["session_config", "body_spec", "check_int", "check_float", "MAX_U64"]

MAX_U64 = (1 << 64) - 1
_CLOCKS = {"lockstep": session_pb2.CLOCK_MODE_LOCKSTEP,
           "realtime": session_pb2.CLOCK_MODE_REALTIME}
_FOOD_KEYS = ("initial", "batch", "period")
_REWARD_KEYS = ("food", "free", "obstacle", "turn")


def check_int(name: str, value, low: int, high: int | None = None) -> int:
    """`value` as an int in [low, high]; TypeError or ValueError naming it."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer, not {value!r}")
    value = int(value)
    if value < low or (high is not None and value > high):
        bound = f"{low} ... {high}" if high is not None else f"at least {low}"
        raise ValueError(f"{name} must be {bound}, not {value}")
    return value


def check_float(name: str, value, low: float | None = None, high: float | None = None,
                low_open: bool = False) -> float:
    """`value` as a finite float within the bounds; TypeError or ValueError
    naming it."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number, not {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, not {value}")
    too_low = low is not None and (value <= low if low_open else value < low)
    if too_low or (high is not None and value > high):
        lo = "" if low is None else (f"> {low:g}" if low_open else f">= {low:g}")
        hi = "" if high is None else f"<= {high:g}"
        raise ValueError(f"{name} must be {' and '.join(x for x in (lo, hi) if x)}, not {value:g}")
    return value


def _base(config) -> session_pb2.SessionConfig:
    if config is None:
        return session_pb2.SessionConfig()
    if isinstance(config, session_pb2.SessionConfig):
        copy = session_pb2.SessionConfig()
        copy.CopyFrom(config)
        return copy
    if isinstance(config, Mapping):
        try:
            return json_format.ParseDict(dict(config), session_pb2.SessionConfig())
        except json_format.ParseError as error:
            raise ValueError(f"config: {error}") from None
    raise TypeError(f"config must be a umwelt.v1.SessionConfig or a dict of its JSON form, "
                    f"not {type(config).__name__}")


def _set_maze(config, maze) -> None:
    if not isinstance(maze, str) or not maze.strip():
        raise TypeError(f"maze must be a built-in maze's name (e.g. 'paper-8x10') or a maze "
                        f"in the maze text format, not {maze!r}")
    if "\n" in maze:
        config.maze.text = maze
    else:
        config.maze.builtin = maze


def _set_table(name: str, message, values, keys, check) -> None:
    if not isinstance(values, Mapping):
        raise TypeError(f"{name} must be a dict with keys among {', '.join(keys)}")
    unknown = sorted(set(values) - set(keys))
    if unknown:
        raise ValueError(f"{name}: unknown key(s) {', '.join(map(str, unknown))}; "
                         f"known: {', '.join(keys)}")
    for key, value in values.items():
        setattr(message, key, check(f"{name}[{key!r}]", value))


def session_config(config=None, *, name: str | None = None, maze: str | None = None,
                   seed: int | None = None, ticks: int | None = None,
                   agents: int | None = None, clock: str | None = None,
                   deadline_ms: int | None = None, period_ms: int | None = None,
                   food: Mapping | None = None, rewards: Mapping | None = None,
                   watch_token: bool | None = None,
                   keyframe_interval: int | None = None) -> session_pb2.SessionConfig:
    """A umwelt.v1.SessionConfig: `config` (a SessionConfig, the dict of its
    JSON form, or None) with the given fields set over it.

    maze: a built-in name ("paper-8x10", "open-8x10") or maze text (a string
    with newlines); seed: the world seed, 0 ... 2^64-1; ticks: the tick
    limit; agents: how many must join before the first tick; clock:
    "lockstep" or "realtime", with deadline_ms or period_ms; food: dict of
    initial, batch, period; rewards: dict of food, free, obstacle, turn;
    watch_token: True for a session only its watch token may watch.
    """
    out = _base(config)
    if name is not None:
        if not isinstance(name, str) or len(name) > 200:
            raise ValueError(f"name must be a string of at most 200 characters, not {name!r}")
        out.name = name
    if maze is not None:
        _set_maze(out, maze)
    if seed is not None:
        out.seed = check_int("seed", seed, 0, MAX_U64)
    if ticks is not None:
        out.tick_limit = check_int("ticks", ticks, 1)
    if agents is not None:
        out.agents = check_int("agents", agents, 1)
    if clock is not None:
        if clock not in _CLOCKS:
            raise ValueError(f"clock must be 'lockstep' or 'realtime', not {clock!r}")
        out.clock.mode = _CLOCKS[clock]
    if deadline_ms is not None:
        out.clock.deadline_ms = check_int("deadline_ms", deadline_ms, 1, 3_600_000)
    if period_ms is not None:
        out.clock.period_ms = check_int("period_ms", period_ms, 1, 3_600_000)
    if food is not None:
        _set_table("food", out.food, food, _FOOD_KEYS,
                   lambda n, v: check_int(n, v, 0, (1 << 32) - 1))
    if rewards is not None:
        _set_table("rewards", out.rewards, rewards, _REWARD_KEYS, check_float)
    if watch_token is not None:
        out.watch_access = (session_pb2.WATCH_ACCESS_TOKEN if watch_token
                            else session_pb2.WATCH_ACCESS_PUBLIC)
    if keyframe_interval is not None:
        out.keyframe_interval = check_int("keyframe_interval", keyframe_interval, 1,
                                          (1 << 32) - 1)
    return out


def body_spec(body="enactive", *, scope: float | None = None,
              packed_percept: bool = True) -> world_pb2.BodySpec:
    """A umwelt.v1.BodySpec: "enactive" (perceives only its results, no
    reward), "scoped" with `scope` δ in cells, 0 < δ <= 1e6 (perceives the
    cells within δ and receives the session's rewards; packed_percept asks
    for the compact form of its percepts), or a BodySpec as it is."""
    if isinstance(body, world_pb2.BodySpec):
        return body
    if body == "enactive":
        if scope is not None:
            raise ValueError("scope is for a scoped body; an enactive body has none")
        return world_pb2.BodySpec(enactive=world_pb2.EnactiveBody())
    if body == "scoped":
        if scope is None:
            raise ValueError("a scoped body needs a scope (cells, 0 < scope <= 1e6)")
        scope = check_float("scope", scope, 0.0, 1e6, low_open=True)
        return world_pb2.BodySpec(scoped=world_pb2.ScopedBody(
            scope=scope, packed_percept=bool(packed_percept)))
    raise ValueError(f"body must be 'enactive', 'scoped' or a umwelt.v1.BodySpec, not {body!r}")
