"""umwelt.envs.UmweltVectorEnv: Gymnasium 1.x VectorEnv semantics, one
ExperimentStream request per step for all sessions, next-step autoreset, and
a vector env of one playing what UmweltEnv plays."""

import numpy as np
import pytest

import umwelt
from umwelt.envs import AutoresetMode, UmweltEnv, UmweltVectorEnv

ACTIONS = [0, 0, 1, 0, 2, 0, 0, 1, 0, 0, 0, 2, 0, 1, 0, 0, 2, 0, 0, 0]


@pytest.fixture
def vector(server):
    made = UmweltVectorEnv(4, server.address, ticks=5)
    yield made
    made.close()


def test_spaces_shapes_and_dtypes(vector):
    assert vector.num_envs == 4
    assert vector.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert vector.single_action_space.n == 3
    assert vector.action_space.shape == (4,)
    assert vector.observation_space["cells"].shape == (4, 9, 9)
    obs, infos = vector.reset(seed=1)
    assert obs in vector.observation_space
    assert obs["cells"].dtype == np.uint8 and obs["heading"].shape == (4,)
    assert infos["tick"].tolist() == [0] * 4 and infos["_tick"].all()
    obs, rewards, terminations, truncations, infos = vector.step(np.array([0, 1, 2, 0]))
    assert obs in vector.observation_space
    assert rewards.shape == (4,) and rewards.dtype == np.float64
    assert terminations.dtype == np.bool_ and not terminations.any() and not truncations.any()
    assert infos["tick"].tolist() == [0] * 4 and infos["_success"].all()
    assert len(set(vector.session_ids)) == 4


def test_a_vector_env_of_one_equals_the_single_env(server):
    vector = UmweltVectorEnv(1, server.address, ticks=6, state_hash=True)
    single = UmweltEnv(server.address, ticks=6)
    try:
        v_obs, v_info = vector.reset(seed=11)
        s_obs, s_info = single.reset(seed=11)
        assert v_info["state_hash"][0] == s_info["state_hash"]
        done = False
        for action in ACTIONS:
            v_obs, v_reward, v_term, v_trunc, v_info = vector.step(np.array([action]))
            if done:  # next-step autoreset: the vector env resets this step
                s_obs, s_info = single.reset()
                s_reward, s_term, s_trunc = 0.0, False, False
            else:
                s_obs, s_reward, s_term, s_trunc, s_info = single.step(action)
            for key in s_obs:
                assert np.array_equal(v_obs[key][0], s_obs[key])
            assert (v_reward[0], v_term[0], v_trunc[0]) == (s_reward, s_term, s_trunc)
            assert v_info["state_hash"][0] == s_info["state_hash"]
            assert v_info["tick"][0] == s_info["tick"]
            done = s_term or s_trunc
    finally:
        vector.close()
        single.close()


def test_next_step_autoreset(vector):
    vector.reset(seed=3)
    first = vector.session_ids
    for step in range(5):
        _, _, _, truncations, infos = vector.step(np.zeros(4, np.int64))
        assert truncations.all() == (step == 4)
    obs, rewards, terminations, truncations, infos = vector.step(np.full(4, 2))
    assert not rewards.any() and not terminations.any() and not truncations.any()
    assert infos["tick"].tolist() == [0] * 4 and not infos["_success"].any()
    assert set(vector.session_ids).isdisjoint(first)
    obs, _, _, _, infos = vector.step(np.zeros(4, np.int64))
    assert infos["tick"].tolist() == [0] * 4 and infos["_success"].all()


def test_one_request_per_step_for_every_session(server, monkeypatch):
    vector = UmweltVectorEnv(16, server.address, ticks=100)
    sent = []
    original = umwelt.ExperimentStream.send
    monkeypatch.setattr(umwelt.ExperimentStream, "send",
                        lambda self, request: (sent.append(len(request.experiments)),
                                               original(self, request))[1])
    try:
        vector.reset(seed=1)
        for _ in range(3):
            vector.step(vector.action_space.sample())
        assert sent == [16, 16, 16]
        ticks = [s.tick for s in vector.client.list_sessions(vector.session_ids,
                                                              omit_config=True)]
        assert ticks == [3] * 16
    finally:
        vector.close()


def test_seeds_and_reset_mask(vector):
    _, infos = vector.reset(seed=[7, 7, 8, 9])
    seeds = [vector.client.get_session(s).config.seed for s in vector.session_ids]
    assert seeds == [7, 7, 8, 9]
    vector.reset(seed=20)
    assert [vector.client.get_session(s).config.seed for s in vector.session_ids] == \
        [20, 21, 22, 23]
    before = vector.session_ids
    mask = np.array([False, True, False, False])
    _, infos = vector.reset(options={"reset_mask": mask})
    after = vector.session_ids
    assert after[1] != before[1] and [after[i] for i in (0, 2, 3)] == [before[i] for i in (0, 2, 3)]
    assert infos["_tick"].tolist() == mask.tolist()


@pytest.mark.parametrize("actions, error", [
    (np.zeros(3, np.int64), ValueError),
    (np.full(4, 3), ValueError),
    (np.array([0, 0, 0, -1]), ValueError),
    (np.zeros(4, np.float64), TypeError),
])
def test_actions_are_checked(vector, actions, error):
    vector.reset(seed=1)
    with pytest.raises(error):
        vector.step(actions)


def test_bad_options_are_named(server, vector):
    with pytest.raises(ValueError, match="num_envs"):
        UmweltVectorEnv(0, server.address)
    with pytest.raises(ValueError, match="seeds for 4 envs"):
        vector.reset(seed=[1, 2])
    with pytest.raises(ValueError, match="reset_mask"):
        vector.reset(options={"reset_mask": [True] * 4})


def test_enactive_bodies_with_valences(server):
    vector = UmweltVectorEnv(3, server.address, body="enactive", intrinsic_reward=True)
    try:
        obs, _ = vector.reset(seed=2)
        assert obs.tolist() == [0, 0, 0] and obs in vector.observation_space
        obs, rewards, _, _, _ = vector.step(np.array([1, 2, 1]))
        assert obs.tolist() == [4, 6, 4]  # 1 + 2 * action + success
        assert rewards.tolist() == [-0.3, -0.3, -0.3]
    finally:
        vector.close()


def test_render_and_close_twice(server):
    vector = UmweltVectorEnv(2, server.address, render_mode="ansi")
    vector.reset(seed=1)
    frames = vector.render()
    assert len(frames) == 2 and all(f.startswith("session s-") for f in frames)
    vector.close()
    vector.close()
    with pytest.raises(RuntimeError, match="closed"):
        vector.step(np.zeros(2, np.int64))
