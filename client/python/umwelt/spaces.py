"""Small stand-ins for gymnasium.spaces, used by umwelt.envs when Gymnasium
is not importable (it is not a Debian package).

Discrete, Box, MultiBinary, MultiDiscrete and Dict with Gymnasium's
semantics for what the envs need: shape, dtype, seed(), sample(),
contains() (and `in`), equality; batch_space() makes the batched space of a
vector env. Where Gymnasium is importable the envs use gymnasium.spaces
instead, so a program written against either works with both.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

__all__ = ["Space", "Discrete", "Box", "MultiBinary", "MultiDiscrete", "Dict", "batch_space"]


class Space:
    """A set of values with a shape and dtype, and a generator to sample it
    (seed() makes the samples reproducible). Not thread-safe."""

    def __init__(self, shape=None, dtype=None, seed=None):
        self._shape = None if shape is None else tuple(int(d) for d in shape)
        self.dtype = None if dtype is None else np.dtype(dtype)
        self._np_random = None
        if seed is not None:
            self.seed(seed)

    @property
    def shape(self):
        return self._shape

    @property
    def np_random(self) -> np.random.Generator:
        if self._np_random is None:
            self.seed()
        return self._np_random

    def seed(self, seed=None) -> list:
        """Seeds the sampler; the seeds used, as a list."""
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))
                                 or seed < 0):
            raise ValueError(f"seed must be a non-negative integer or None, not {seed!r}")
        sequence = np.random.SeedSequence(None if seed is None else int(seed))
        self._np_random = np.random.Generator(np.random.PCG64(sequence))
        return [int(sequence.entropy)]

    def contains(self, x) -> bool:
        raise NotImplementedError

    def sample(self, mask=None):
        raise NotImplementedError

    def __contains__(self, x) -> bool:
        return self.contains(x)


class Discrete(Space):
    """The integers start ... start + n - 1, as np.int64."""

    def __init__(self, n: int, seed=None, start: int = 0):
        if int(n) <= 0:
            raise ValueError(f"Discrete needs n > 0, not {n}")
        self.n = np.int64(n)
        self.start = np.int64(start)
        super().__init__((), np.int64, seed)

    def sample(self, mask=None):
        if mask is not None:
            allowed = np.flatnonzero(np.asarray(mask, dtype=np.int8))
            if allowed.size == 0:
                return self.start
            return np.int64(self.start + self.np_random.choice(allowed))
        return np.int64(self.start + self.np_random.integers(self.n))

    def contains(self, x) -> bool:
        if isinstance(x, (int, np.integer)) and not isinstance(x, bool):
            value = int(x)
        elif isinstance(x, np.ndarray) and x.shape == () and np.issubdtype(x.dtype, np.integer):
            value = int(x)
        else:
            return False
        return int(self.start) <= value < int(self.start + self.n)

    def __repr__(self):
        return f"Discrete({self.n})" if self.start == 0 else f"Discrete({self.n}, start={self.start})"

    def __eq__(self, other):
        return isinstance(other, Discrete) and self.n == other.n and self.start == other.start


class Box(Space):
    """Arrays of `shape` and `dtype` with low <= x <= high elementwise."""

    def __init__(self, low, high, shape=None, dtype=np.float32, seed=None):
        dtype = np.dtype(dtype)
        if shape is None:
            shape = np.broadcast(np.asarray(low), np.asarray(high)).shape
        shape = tuple(int(d) for d in shape)
        self.low = np.broadcast_to(np.asarray(low, dtype=dtype), shape).copy()
        self.high = np.broadcast_to(np.asarray(high, dtype=dtype), shape).copy()
        if np.any(self.low > self.high):
            raise ValueError("Box needs low <= high")
        super().__init__(shape, dtype, seed)

    def sample(self, mask=None):
        if np.issubdtype(self.dtype, np.integer):
            return self.np_random.integers(self.low, self.high, endpoint=True,
                                           dtype=self.dtype).reshape(self.shape)
        return self.np_random.uniform(self.low, self.high).astype(self.dtype).reshape(self.shape)

    def contains(self, x) -> bool:
        if not isinstance(x, np.ndarray):
            try:
                x = np.asarray(x, dtype=self.dtype)
            except (ValueError, TypeError):
                return False
        return bool(np.can_cast(x.dtype, self.dtype) and x.shape == self.shape
                    and np.all(x >= self.low) and np.all(x <= self.high))

    def __repr__(self):
        return f"Box({self.low.min()}, {self.high.max()}, {self.shape}, {self.dtype})"

    def __eq__(self, other):
        return (isinstance(other, Box) and self.shape == other.shape and self.dtype == other.dtype
                and np.array_equal(self.low, other.low) and np.array_equal(self.high, other.high))


class MultiBinary(Space):
    """Arrays of 0 and 1 (np.int8) of shape `n` (an int or a shape)."""

    def __init__(self, n, seed=None):
        self.n = n
        shape = (int(n),) if isinstance(n, (int, np.integer)) else tuple(int(d) for d in n)
        super().__init__(shape, np.int8, seed)

    def sample(self, mask=None):
        return self.np_random.integers(0, 2, size=self.shape, dtype=np.int8)

    def contains(self, x) -> bool:
        if isinstance(x, (list, tuple)):
            x = np.array(x)
        return bool(isinstance(x, np.ndarray) and x.shape == self.shape
                    and np.issubdtype(x.dtype, np.integer) and np.all((x == 0) | (x == 1)))

    def __repr__(self):
        return f"MultiBinary({self.n})"

    def __eq__(self, other):
        return isinstance(other, MultiBinary) and self.shape == other.shape


class MultiDiscrete(Space):
    """Arrays of integers 0 <= x[i] < nvec[i] (np.int64)."""

    def __init__(self, nvec, dtype=np.int64, seed=None):
        self.nvec = np.asarray(nvec, dtype=dtype)
        if np.any(self.nvec <= 0):
            raise ValueError("MultiDiscrete needs every nvec > 0")
        super().__init__(self.nvec.shape, dtype, seed)

    def sample(self, mask=None):
        return (self.np_random.random(self.nvec.shape) * self.nvec).astype(self.dtype)

    def contains(self, x) -> bool:
        if isinstance(x, (list, tuple)):
            x = np.array(x)
        return bool(isinstance(x, np.ndarray) and x.shape == self.shape
                    and np.issubdtype(x.dtype, np.integer) and np.all(x >= 0)
                    and np.all(x < self.nvec))

    def __repr__(self):
        return f"MultiDiscrete({self.nvec})"

    def __eq__(self, other):
        return isinstance(other, MultiDiscrete) and np.array_equal(self.nvec, other.nvec)


class Dict(Space, Mapping):
    """Dicts with the given keys, each value in its own space."""

    def __init__(self, spaces, seed=None):
        self.spaces = dict(spaces)
        super().__init__(None, None, None)
        if seed is not None:
            self.seed(seed)

    def seed(self, seed=None) -> list:
        seeds = super().seed(seed)
        for i, space in enumerate(self.spaces.values()):
            seeds += space.seed(None if seed is None else int(seed) + i + 1)
        return seeds

    def sample(self, mask=None):
        return {key: space.sample() for key, space in self.spaces.items()}

    def contains(self, x) -> bool:
        return (isinstance(x, Mapping) and x.keys() == self.spaces.keys()
                and all(space.contains(x[key]) for key, space in self.spaces.items()))

    def __getitem__(self, key):
        return self.spaces[key]

    def __iter__(self):
        return iter(self.spaces)

    def __len__(self):
        return len(self.spaces)

    def __repr__(self):
        return "Dict(" + ", ".join(f"{k!r}: {s}" for k, s in self.spaces.items()) + ")"

    def __eq__(self, other):
        return isinstance(other, Dict) and self.spaces == other.spaces

    __hash__ = None


def batch_space(space: Space, n: int) -> Space:
    """The space of `n` values of `space` stacked along a first axis, as
    gymnasium.vector.utils.batch_space makes it."""
    if isinstance(space, Box):
        return Box(np.stack([space.low] * n), np.stack([space.high] * n), dtype=space.dtype)
    if isinstance(space, Discrete):
        if space.start != 0:
            raise NotImplementedError("batch_space of a Discrete with start != 0")
        return MultiDiscrete(np.full((n,), space.n, dtype=space.dtype), dtype=space.dtype)
    if isinstance(space, MultiDiscrete):
        return Box(np.zeros((n, *space.shape), dtype=space.dtype),
                   np.stack([space.nvec - 1] * n), dtype=space.dtype)
    if isinstance(space, MultiBinary):
        return Box(0, 1, (n, *space.shape), dtype=space.dtype)
    if isinstance(space, Dict):
        return Dict({key: batch_space(sub, n) for key, sub in space.spaces.items()})
    raise TypeError(f"cannot batch {space!r}")
