"""umwelt.envs.ParallelEnv: PettingZoo's parallel API over one multi-agent
lockstep session."""

import pytest

import umwelt
from umwelt.envs import ParallelEnv


@pytest.fixture
def parallel(server):
    made = ParallelEnv(server.address, ticks=5)
    yield made
    made.close()


def test_two_agents_in_one_lockstep_session(parallel):
    assert parallel.possible_agents == ["agent-1", "agent-2"]
    assert parallel.observation_space("agent-1") is parallel.observation_space("agent-1")
    assert parallel.action_space("agent-2").n == 3
    observations, infos = parallel.reset(seed=4)
    assert parallel.agents == parallel.possible_agents
    assert set(observations) == set(infos) == set(parallel.agents)
    info = parallel.client.get_session(parallel.session_id)
    assert len(info.agents) == 2 and info.config.agents == 2 and info.status == umwelt.RUNNING
    observations, rewards, terminations, truncations, infos = parallel.step(
        {"agent-1": 0, "agent-2": 1})
    for agent in parallel.agents:
        assert observations[agent] in parallel.observation_space(agent)
        assert isinstance(rewards[agent], float) and terminations[agent] is False
        assert infos[agent]["tick"] == 0
    assert infos["agent-1"]["state_hash"] == infos["agent-2"]["state_hash"]
    assert parallel.client.get_session(parallel.session_id).tick == 1


def test_the_tick_limit_truncates_every_agent(parallel):
    parallel.reset(seed=1)
    for step in range(5):
        _, _, terminations, truncations, _ = parallel.step({a: 0 for a in parallel.agents})
        assert set(truncations.values()) == {step == 4} and not any(terminations.values())
    assert parallel.agents == []
    with pytest.raises(RuntimeError, match="reset"):
        parallel.step({})


def test_all_experiments_of_a_tick_in_one_request(server, monkeypatch):
    parallel = ParallelEnv(server.address, num_agents=3, ticks=10)
    sent = []
    original = umwelt.ExperimentStream.send
    monkeypatch.setattr(umwelt.ExperimentStream, "send",
                        lambda self, request: (sent.append(len(request.experiments)),
                                               original(self, request))[1])
    try:
        parallel.reset(seed=2)
        for _ in range(4):
            parallel.step({a: 0 for a in parallel.agents})
        assert sent == [3, 3, 3, 3]
    finally:
        parallel.close()


def test_the_same_seed_gives_the_same_ticks(parallel):
    def episode(seed):
        parallel.reset(seed=seed)
        return [parallel.step({"agent-1": a, "agent-2": (a + 1) % 3})[4]["agent-1"]["state_hash"]
                for a in (0, 0, 1, 0)]
    assert episode(8) == episode(8)
    assert episode(8) != episode(9)


def test_actions_are_checked(parallel):
    parallel.reset(seed=1)
    with pytest.raises(ValueError, match="missing"):
        parallel.step({"agent-1": 0})
    with pytest.raises(ValueError, match="not live"):
        parallel.step({"agent-1": 0, "agent-2": 0, "agent-9": 0})
    with pytest.raises(ValueError, match="agent-2"):
        parallel.step({"agent-1": 0, "agent-2": 5})
    with pytest.raises(TypeError):
        parallel.step([0, 0])


def test_mixed_bodies_render_and_state(server):
    parallel = ParallelEnv(server.address, num_agents=2, body=["scoped", "enactive"],
                           render_mode="ansi", intrinsic_reward=True)
    try:
        observations, _ = parallel.reset(seed=3)
        assert isinstance(observations["agent-1"], dict) and observations["agent-2"] == 0
        _, rewards, _, _, _ = parallel.step({"agent-1": 1, "agent-2": 1})
        assert rewards["agent-2"] == -0.3  # the enactive body's valence
        frame = parallel.render()
        assert "agent-1" in frame and "agent-2" in frame and "2-9 a-z agents" in frame
        state = parallel.state()
        assert state.shape == (8, 10) and (state == 4).sum() == 2
    finally:
        parallel.close()
        parallel.close()


def test_bad_options_are_named(server):
    with pytest.raises(ValueError, match="num_agents"):
        ParallelEnv(server.address, num_agents=0)
    with pytest.raises(ValueError, match="kinds of body"):
        ParallelEnv(server.address, num_agents=2, body=["scoped"])
