"""Gymnasium's and PettingZoo's own checkers on the envs, where those
packages are importable (neither is a Debian package; the tests are skipped,
saying so, where they are not). The envs then subclass gymnasium.Env,
gymnasium.vector.VectorEnv and pettingzoo.ParallelEnv and use
gymnasium.spaces."""

import warnings

import numpy as np
import pytest

from umwelt.envs import ParallelEnv, UmweltEnv, UmweltVectorEnv


def gymnasium_or_skip():
    return pytest.importorskip("gymnasium", reason="Gymnasium is not importable")


@pytest.mark.parametrize("kwargs", [{}, {"body": "enactive"},
                                    {"body": "enactive", "intrinsic_reward": True},
                                    {"render_mode": "ansi"}, {"scope": 2048}])
def test_check_env_passes(kwargs):
    gymnasium = gymnasium_or_skip()
    from gymnasium.utils.env_checker import check_env  # pylint: disable=import-outside-toplevel
    env = UmweltEnv(**kwargs)
    assert isinstance(env, gymnasium.Env)
    assert isinstance(env.observation_space, gymnasium.spaces.Space)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    env.close()
    # The one warning: a raw env has no spec to make its other render modes.
    assert [str(w.message) for w in caught if "spec" not in str(w.message)] == []


def test_check_env_passes_on_the_registered_env_without_a_warning():
    gymnasium = gymnasium_or_skip()
    from gymnasium.utils.env_checker import check_env  # pylint: disable=import-outside-toplevel
    env = gymnasium.make("umwelt/Maze-v0", ticks=300)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    env.close()
    assert [str(w.message) for w in caught] == []


def test_sync_vector_env_of_the_single_env_equals_the_vector_env(server):
    gymnasium = gymnasium_or_skip()
    sync = gymnasium.vector.SyncVectorEnv(
        [lambda: UmweltEnv(server.address, ticks=5) for _ in range(3)])
    ours = UmweltVectorEnv(3, server.address, ticks=5, state_hash=True)
    assert isinstance(ours, gymnasium.vector.VectorEnv)
    assert ours.observation_space == sync.observation_space
    assert ours.action_space == sync.action_space
    try:
        a, a_info = sync.reset(seed=30)
        b, b_info = ours.reset(seed=30)
        assert np.array_equal(a_info["state_hash"], b_info["state_hash"])
        rng = np.random.default_rng(0)
        for _ in range(14):  # past two autoresets
            actions = rng.integers(0, 3, size=3)
            a = sync.step(actions)
            b = ours.step(actions)
            for key in a[0]:
                assert np.array_equal(a[0][key], b[0][key])
            for x, y in zip(a[1:4], b[1:4]):
                assert np.array_equal(x, y)
            assert np.array_equal(a[4]["state_hash"], b[4]["state_hash"])
            assert np.array_equal(a[4]["tick"], b[4]["tick"])
    finally:
        sync.close()
        ours.close()


def test_gymnasium_vector_wrappers_take_the_vector_env(server):
    gymnasium_or_skip()
    from gymnasium.wrappers.vector import RecordEpisodeStatistics  # pylint: disable=C0415
    env = RecordEpisodeStatistics(UmweltVectorEnv(4, server.address, ticks=10))
    env.reset(seed=1)
    for _ in range(10):
        *_, infos = env.step(env.action_space.sample())
    assert infos["episode"]["l"].tolist() == [10] * 4
    env.close()


def test_parallel_api_test_passes():
    pytest.importorskip("pettingzoo", reason="PettingZoo is not importable")
    from pettingzoo import ParallelEnv as PettingZooParallelEnv  # pylint: disable=C0415
    from pettingzoo.test import parallel_api_test  # pylint: disable=import-outside-toplevel
    env = ParallelEnv()
    assert isinstance(env, PettingZooParallelEnv)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        parallel_api_test(env, num_cycles=1000)
    env.close()
    assert [str(w.message) for w in caught] == []


def test_parallel_seed_test_passes(server):
    pytest.importorskip("pettingzoo", reason="PettingZoo is not importable")
    from pettingzoo.test import parallel_seed_test  # pylint: disable=import-outside-toplevel
    parallel_seed_test(lambda: ParallelEnv(server.address, ticks=200), num_cycles=200)
