"""umwelt.envs.UmweltEnv: Gymnasium 1.x semantics against real servers (its
embedded one and a given one), determinism, rendering, errors, and the
embedded server's lifetime."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import umwelt
from conftest import children_of, cli, server_bin, wait_for
from umwelt.envs import NOTHING_YET, PAPER_VALENCES, UmweltEnv, interaction

ACTIONS = [0, 0, 1, 0, 2, 0, 0, 1, 0, 0, 0, 2] * 10


@pytest.fixture
def env(server):
    made = UmweltEnv(server.address, ticks=200)
    yield made
    made.close()


def run(env, seed, actions=ACTIONS):
    """Observations, rewards and state hashes of an episode's start."""
    obs, info = env.reset(seed=seed)
    observations, rewards, hashes = [obs], [], [info["state_hash"]]
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        observations.append(obs)
        rewards.append(reward)
        hashes.append(info["state_hash"])
        if terminated or truncated:
            break
    return observations, rewards, hashes


def same_observations(a, b) -> bool:
    return len(a) == len(b) and all(
        all(np.array_equal(x[k], y[k]) for k in x) if isinstance(x, dict) else x == y
        for x, y in zip(a, b))


def test_the_default_env_plays_the_papers_maze_on_an_embedded_server():
    env = UmweltEnv()
    try:
        assert env.action_space.n == 3
        space = env.observation_space
        assert set(space.spaces) == {"cells", "heading", "position"}
        assert space["cells"].shape == (9, 9) and space["cells"].dtype == np.uint8  # scope 4
        assert space["position"].high.tolist() == [9, 7]  # the paper's 10 x 8 maze
        obs, info = env.reset(seed=1)
        assert obs in space and isinstance(info, dict) and info["tick"] == 0
        assert obs["cells"][4, 4] == 1  # the body's own cell, free
        obs, reward, terminated, truncated, info = env.step(0)
        assert obs in space and isinstance(reward, float)
        assert terminated is False and truncated is False
        assert set(info) == {"tick", "success", "state_hash", "food"}
        assert isinstance(info["state_hash"], np.uint64)
        info_config = env.client.get_session(env.session_id).config
        assert info_config.maze.builtin == "paper-8x10" and info_config.tick_limit == 1000
        assert env.client.get_session(env.session_id).agents[0].body.scoped.scope == 4
    finally:
        env.close()


def test_the_same_seed_gives_the_same_episode(env):
    first = run(env, 5)
    second = run(env, 5)
    assert same_observations(first[0], second[0])
    assert first[1] == second[1] and first[2] == second[2]
    other = run(env, 6)
    assert other[2] != first[2]


def test_a_reset_without_seed_follows_the_seeded_one(env):
    env.reset(seed=9)
    _, first = env.reset()
    env.reset(seed=9)
    _, again = env.reset()
    assert first["state_hash"] == again["state_hash"]
    assert env.client.get_session(env.session_id).config.seed == int(
        np.random.Generator(np.random.PCG64(np.random.SeedSequence(9))).integers(0, 1 << 63))


def test_the_tick_limit_is_truncation(server):
    env = UmweltEnv(server.address, ticks=10)
    try:
        env.reset(seed=2)
        ends = [env.step(0)[2:4] for _ in range(10)]
        assert ends == [(False, False)] * 9 + [(False, True)]
        with pytest.raises(RuntimeError, match="reset"):
            env.step(0)
        env.reset()
        assert env.step(1)[3] is False
    finally:
        env.close()


def test_an_enactive_body_sees_only_its_results(server):
    env = UmweltEnv(server.address, body="enactive", ticks=50)
    try:
        assert env.observation_space.n == 7
        obs, _ = env.reset(seed=3)
        assert obs == NOTHING_YET and interaction(obs) is None
        obs, reward, _, _, info = env.step(1)
        assert interaction(obs) == (1, True) and reward == 0.0 and info["success"]
    finally:
        env.close()
    env = UmweltEnv(server.address, body="enactive", intrinsic_reward=True, ticks=50)
    try:
        env.reset(seed=3)
        seen = set()
        for action in ACTIONS[:40]:
            obs, reward, _, _, _ = env.step(action)
            act, success = interaction(obs)
            name = "step" if act == 0 and success else "bump" if act == 0 else \
                ("turn_left", "turn_right")[act - 1]
            assert reward == PAPER_VALENCES[name]
            seen.add(name)
        assert {"step", "turn_left", "turn_right"} <= seen
    finally:
        env.close()


def test_render_draws_what_umwelt_watch_draws(server):
    env = UmweltEnv(server.address, render_mode="ansi", ticks=50)
    try:
        env.reset(seed=4)
        for action in ACTIONS[:7]:
            env.step(action)
        mine = env.render().splitlines()
        theirs = cli(server.address, "watch", env.session_id, "--once").splitlines()
        assert len(mine) == len(theirs)
        for a, b in zip(mine, theirs):  # the CLI's view holds no last event
            assert a.startswith(b), (a, b)
        assert mine[0] == f"session {env.session_id}  tick 7/50  RUNNING  food " \
                          f"{mine[0].split()[-1]}"
        assert any(c in "".join(mine[2:10]) for c in "^>v<") and "*" in "".join(mine[2:10])
    finally:
        env.close()


@pytest.mark.parametrize("kwargs, error", [
    ({"body": "winged"}, ValueError),
    ({"scope": 0}, ValueError),
    ({"ticks": 0}, ValueError),
    ({"render_mode": "human"}, ValueError),
    ({"maze": 3}, TypeError),
    ({"config": {"clock": {"mode": "CLOCK_MODE_REALTIME"}}}, ValueError),
    ({"intrinsic_reward": True}, ValueError),
    ({"body": "enactive", "valences": {"jump": 1}}, ValueError),
    ({"wait": -1}, ValueError),
    ({"server": 42}, TypeError),
])
def test_bad_options_are_named(server, kwargs, error):
    kwargs.setdefault("server", server.address)
    with pytest.raises(error):
        UmweltEnv(**kwargs)


def test_bad_calls_are_named(env):
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    env.reset(seed=1)
    for action, error in ((3, ValueError), (-1, ValueError), ("step", TypeError),
                          (1.5, TypeError), (True, TypeError)):
        with pytest.raises(error, match="action"):
            env.step(action)
    assert env.step(np.int64(2))[4]["tick"] == 0
    assert env.step(np.array(0))[4]["tick"] == 1
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=-1)
    with pytest.raises(TypeError, match="options"):
        env.reset(options="fast")


def test_unknown_maze_is_the_servers_invalid_argument(server):
    with pytest.raises(umwelt.InvalidArgument) as caught:
        UmweltEnv(server.address, maze="no-such-maze")
    assert "paper-8x10" in caught.value.details


def test_a_borrowed_client_stays_open(client):
    env = UmweltEnv(client, ticks=20)
    env.reset(seed=1)
    env.step(0)
    env.close()
    assert client.server_info().protocol == "umwelt.v1"


def test_a_session_closed_under_the_env(env, client):
    env.reset(seed=1)
    env.step(0)
    client.close_session(env.session_id)
    with pytest.raises(umwelt.SessionEnded):
        env.step(0)
    env.reset(seed=1)  # a new session plays on
    env.step(0)


def test_a_killed_embedded_server_is_an_exception_not_a_hang():
    env = UmweltEnv()
    try:
        env.reset(seed=1)
        env.step(0)
        os.kill(env._link.embedded.pid, signal.SIGKILL)  # pylint: disable=protected-access
        started = time.monotonic()
        with pytest.raises(umwelt.ServerExited) as caught:
            env.step(0)
        assert time.monotonic() - started < 5
        assert "exited with status -9" in str(caught.value)
    finally:
        env.close()


def test_close_twice_is_harmless_and_leaves_no_child():
    before = set(children_of(os.getpid()))
    env = UmweltEnv()
    pid = env._link.embedded.pid  # pylint: disable=protected-access
    assert pid in children_of(os.getpid())
    env.reset(seed=1)
    env.close()
    env.close()
    assert set(children_of(os.getpid())) <= before
    with pytest.raises(RuntimeError, match="closed"):
        env.reset()


@pytest.mark.parametrize("ending", ["exit", "sigkill"])
def test_the_embedded_server_ends_with_the_process(ending):
    program = textwrap.dedent("""
        import os, signal, sys, time
        from umwelt.envs import UmweltEnv
        env = UmweltEnv()
        env.reset(seed=1)
        print(env._link.embedded.pid, flush=True)
        if sys.argv[1] == "sigkill":
            os.kill(os.getpid(), signal.SIGKILL)
    """)
    env_vars = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path),
                    UMWELT_SERVER_BIN=server_bin())
    result = subprocess.run([sys.executable, "-c", program, ending], capture_output=True,
                            text=True, timeout=30, env=env_vars, check=False)
    pid = int(result.stdout.split()[0])
    wait_for(lambda: not os.path.exists(f"/proc/{pid}") or
             open(f"/proc/{pid}/stat", encoding="utf-8").read().rsplit(")", 1)[1].split()[0]
             == "Z", seconds=10, what=f"the end of the server {pid} after {ending}")


def test_a_missing_server_binary_says_how_to_point_at_one(monkeypatch):
    with pytest.raises(FileNotFoundError, match="/no/such/umwelt-server"):
        UmweltEnv(server_bin="/no/such/umwelt-server")
    monkeypatch.setenv("UMWELT_SERVER_BIN", "/no/such/server")
    with pytest.raises(FileNotFoundError, match="UMWELT_SERVER_BIN"):
        UmweltEnv()


def test_the_server_next_to_the_build_tree_is_found(monkeypatch):
    package = os.path.dirname(umwelt.__file__)
    if not package.endswith(os.path.join("client", "python", "lib", "umwelt")):
        pytest.skip("the package is not imported from a build tree")
    monkeypatch.delenv("UMWELT_SERVER_BIN", raising=False)
    expected = os.path.normpath(os.path.join(package, "..", "..", "..", "..", "bin",
                                             "umwelt-server"))
    assert umwelt.find_server_binary() == expected


def test_a_config_of_ones_own_is_kept(server):
    env = UmweltEnv(server.address, config={"maze": {"builtin": "open-8x10"}, "tickLimit": 30,
                                            "food": {"initial": 2}})
    try:
        env.reset(seed=1)
        config = env.client.get_session(env.session_id).config
        assert config.maze.builtin == "open-8x10" and config.tick_limit == 30
        assert config.food.initial == 2 and config.seed == 1 and config.agents == 1
        assert config.clock.deadline_ms == 3_600_000  # the env's default
    finally:
        env.close()
    env = UmweltEnv(server.address, maze="open-8x10", ticks=40, deadline_ms=500)
    try:
        env.reset(seed=1)
        config = env.client.get_session(env.session_id).config
        assert (config.maze.builtin, config.tick_limit, config.clock.deadline_ms) == \
            ("open-8x10", 40, 500)
    finally:
        env.close()
