"""umwelt.spaces: the stand-ins for gymnasium.spaces when Gymnasium is absent."""

import numpy as np
import pytest

from umwelt import spaces


def test_discrete_samples_and_contains():
    space = spaces.Discrete(3, seed=5)
    assert space.shape == () and space.dtype == np.int64
    samples = [space.sample() for _ in range(50)]
    assert all(isinstance(s, np.int64) and s in space for s in samples)
    assert set(int(s) for s in samples) == {0, 1, 2}
    assert 3 not in space and -1 not in space and 1.0 not in space and True not in space
    assert np.int64(2) in space and np.array(1) in space
    assert spaces.Discrete(3, seed=5).sample() == spaces.Discrete(3, seed=5).sample()
    assert space.sample(mask=np.array([0, 0, 1], np.int8)) == 2


def test_box_bounds_shape_dtype():
    box = spaces.Box(0, 4, (3, 3), np.uint8, seed=1)
    sample = box.sample()
    assert sample.shape == (3, 3) and sample.dtype == np.uint8 and sample in box
    assert np.zeros((3, 3), np.uint8) in box
    assert np.full((3, 3), 5, np.uint8) not in box
    assert np.zeros((2, 3), np.uint8) not in box
    assert np.zeros((3, 3), np.float64) not in box  # cannot cast float64 to uint8
    positions = spaces.Box(np.zeros(2, np.int64), np.array([9, 7]), (2,), np.int64)
    assert np.array([9, 7]) in positions and np.array([10, 0]) not in positions
    with pytest.raises(ValueError):
        spaces.Box(1, 0, (2,))


def test_multibinary_and_multidiscrete():
    mb = spaces.MultiBinary(4, seed=2)
    assert mb.sample().shape == (4,) and mb.sample() in mb
    assert np.array([0, 1, 1, 0]) in mb and np.array([0, 2, 1, 0]) not in mb
    md = spaces.MultiDiscrete([3, 3], seed=2)
    assert md.sample() in md and np.array([2, 2]) in md and np.array([3, 0]) not in md


def test_dict_of_spaces():
    d = spaces.Dict({"cells": spaces.Box(0, 4, (2, 2), np.uint8),
                     "heading": spaces.Discrete(4)}, seed=3)
    sample = d.sample()
    assert set(sample) == {"cells", "heading"} and sample in d
    assert {"cells": np.zeros((2, 2), np.uint8), "heading": np.int64(1)} in d
    assert {"cells": np.zeros((2, 2), np.uint8)} not in d
    assert d["heading"] == spaces.Discrete(4)
    assert list(d) == ["cells", "heading"]
    other = spaces.Dict({"cells": spaces.Box(0, 4, (2, 2), np.uint8),
                         "heading": spaces.Discrete(4)}, seed=3)
    assert d == other


def test_seed_rejects_bad_values():
    with pytest.raises(ValueError):
        spaces.Discrete(2).seed(-1)
    with pytest.raises(ValueError):
        spaces.Discrete(2).seed("x")
    with pytest.raises(ValueError):
        spaces.Discrete(0)


def test_batch_space():
    single = spaces.Dict({"cells": spaces.Box(0, 4, (3, 3), np.uint8),
                          "heading": spaces.Discrete(4)})
    batched = spaces.batch_space(single, 5)
    assert batched["cells"].shape == (5, 3, 3) and batched["cells"].dtype == np.uint8
    assert batched["heading"] == spaces.MultiDiscrete([4] * 5)
    actions = spaces.batch_space(spaces.Discrete(3), 2)
    assert np.array([0, 2]) in actions and np.array([0, 3]) not in actions
