"""umwelt.Agent and AgentGroup: exactly-once (tick, seq), resumption after a
lost connection, catching up, a killed server, batching."""

import logging
import os
import signal
import subprocess
import sys
import time

import pytest

import umwelt
from conftest import SOURCE_DIR, start_server, wait_for


def play(agent, kinds=("step", "turn_left", "step", "turn_right")):
    """Results until the episode ends."""
    results = []
    while True:
        result = agent.experiment(kinds[len(results) % len(kinds)])
        results.append(result)
        if result.status != umwelt.RUNNING:
            return results


def test_agent_plays_to_truncated(client):
    sid = client.create_session(ticks=40, seed=6).session.session_id
    agent = umwelt.Agent(client, sid, "scoped", scope=2, name="test agent")
    assert agent.join_response.body.has_percept and agent.tick == 0
    results = play(agent)
    assert [r.tick for r in results] == list(range(40))
    assert [r.seq for r in results] == list(range(1, 41))
    assert results[-1].status == umwelt.TRUNCATED and agent.status == umwelt.TRUNCATED
    assert all(r.HasField("percept") and r.HasField("reward") for r in results)
    with pytest.raises(umwelt.SessionEnded) as caught:
        agent.experiment("step")
    assert caught.value.status == "TRUNCATED"
    assert agent.missed == 0 and agent.reconnects == 0
    agent.close()
    agent.close()


def test_session_closed_under_the_agent(client):
    sid = client.create_session(ticks=1000).session.session_id
    agent = umwelt.Agent(client, sid, "enactive")
    agent.experiment("step")
    client.close_session(sid)
    with pytest.raises(umwelt.SessionEnded) as caught:
        agent.experiment("step")
    assert caught.value.status == "CLOSED" and "for tick 1 of agent-1" in str(caught.value)


@pytest.fixture
def flaky_proxy(server):
    """A TCP proxy in front of the server that resets the first connection
    after 4000 bytes (agents/python/tests/flaky_proxy.py)."""
    proxy = subprocess.Popen(  # pylint: disable=consider-using-with
        [sys.executable, os.path.join(SOURCE_DIR, "agents", "python", "tests", "flaky_proxy.py"),
         server.address, "4000"], stdout=subprocess.PIPE, text=True)
    line = proxy.stdout.readline()
    assert line.startswith("listening on "), line
    yield line.split()[-1]
    proxy.kill()
    proxy.wait()


@pytest.mark.parametrize("transport", ["auto", "stream"])
def test_resumes_after_a_lost_connection_with_the_same_tick_and_seq(flaky_proxy, client,
                                                                    caplog, transport):
    sid = client.create_session(ticks=300, seed=3).session.session_id
    caplog.set_level(logging.WARNING, logger="umwelt")
    with umwelt.Client(flaky_proxy) as through_proxy:
        agent = umwelt.Agent(through_proxy, sid, "enactive", reconnects=5, transport=transport)
        results = play(agent)
    assert agent.reconnects >= 1
    assert "re-sending tick" in caplog.text and "(attempt 1 of 5)" in caplog.text
    assert [r.tick for r in results] == list(range(300))  # no tick lost or repeated
    score = client.get_session(sid).agents[0].score
    assert score.idles == 0
    turns = sum(r.experiment != umwelt.STEP for r in results)
    assert score.steps + score.bumps + turns == 300  # each applied once


@pytest.mark.parametrize("transport", ["auto", "stream"])
def test_catches_up_after_a_tick_it_missed(client, transport):
    sid = client.create_session(ticks=1000, deadline_ms=50).session.session_id
    agent = umwelt.Agent(client, sid, "enactive", transport=transport)
    agent.experiment("step")
    time.sleep(0.3)  # the tick's deadline passes: the body idles
    result = agent.experiment("step")
    assert result.tick > 1 and agent.missed == result.tick - 1
    assert client.get_session(sid).agents[0].score.idles >= agent.missed


def test_a_killed_server_raises_and_does_not_hang():
    server = start_server()
    try:
        with umwelt.Client(server.address, timeout=3) as c:
            sid = c.create_session(ticks=1000).session.session_id
            agent = umwelt.Agent(c, sid, "enactive", reconnects=2, wait=10)
            agent.experiment("step")
            os.kill(server.pid, signal.SIGKILL)
            wait_for(lambda: not server.running(), what="the server's end")
            started = time.monotonic()
            with pytest.raises(umwelt.Unavailable) as caught:
                agent.experiment("step")
            assert time.monotonic() - started < 5  # two backoffs: 0.2 s and 0.4 s
            assert caught.value.code.name == "UNAVAILABLE"
            assert agent.reconnects == 2
    finally:
        server.stop()


def test_alive_hook_gives_up_at_once_when_the_server_exited():
    server = start_server()
    try:
        with umwelt.Client(server.address, timeout=3) as c:
            sid = c.create_session(ticks=1000).session.session_id
            agent = umwelt.Agent(c, sid, "enactive", reconnects=5, alive=server.running)
            agent.experiment("step")
            os.kill(server.pid, signal.SIGKILL)
            wait_for(lambda: not server.running(), what="the server's end")
            with pytest.raises(umwelt.ServerExited):
                agent.experiment("step")
            assert agent.reconnects == 0
    finally:
        server.stop()


@pytest.mark.parametrize("transport", ["auto", "stream"])
def test_each_wait_is_bounded(client, transport):
    # Two agents must join; one never plays, so a result never comes.
    sid = client.create_session(ticks=10, agents=2, deadline_ms=3_600_000).session.session_id
    agent = umwelt.Agent(client, sid, "enactive", wait=0.5, transport=transport)
    umwelt.Agent(client, sid, "enactive")
    started = time.monotonic()
    with pytest.raises(umwelt.DeadlineExceeded):
        agent.experiment("step")
    assert time.monotonic() - started < 3


def test_a_group_steps_many_sessions_in_one_request(client, monkeypatch):
    sids = [c.session.session_id for c in client.create_sessions([{"tickLimit": 5}] * 8)]
    joins = client.join_all(sids, "scoped", scope=3)
    group = umwelt.AgentGroup(client, [umwelt.Seat(j) for j in joins])
    sent = []
    original = umwelt.ExperimentStream.send
    monkeypatch.setattr(umwelt.ExperimentStream, "send",
                        lambda self, request: (sent.append(len(request.experiments)),
                                               original(self, request))[1])
    for tick in range(5):
        results = group.step([umwelt.STEP] * 8)
        assert [r.session_id for r in results] == sids and {r.tick for r in results} == {tick}
    assert sent == [8] * 5
    assert [s.tick for s in client.list_sessions(sids, omit_config=True)] == [5] * 8
    group.close()
    group.close()


def test_a_group_steps_some_of_its_agents(client):
    sids = [c.session.session_id for c in client.create_sessions([{"tickLimit": 5}] * 4)]
    group = umwelt.AgentGroup(client, [umwelt.Seat(j) for j in client.join_all(sids)])
    results = group.step([umwelt.TURN_LEFT, umwelt.STEP], indices=[3, 1])
    assert [r.session_id for r in results] == [sids[3], sids[1]]
    assert [s.tick for s in client.list_sessions(sids, omit_config=True)] == [0, 1, 0, 1]
    results = group.step([umwelt.STEP] * 4)
    assert [r.tick for r in results] == [0, 1, 0, 1]
    group.close()


@pytest.mark.parametrize("transport", ["auto", "stream"])
def test_group_refusals_name_the_agent(client, transport):
    sid = client.create_session(ticks=5).session.session_id
    join = client.join(sid, "enactive")
    seat = umwelt.Seat(join)
    seat.token = "0" * 32  # another agent's token, say
    group = umwelt.AgentGroup(client, [seat], transport=transport)
    with pytest.raises(umwelt.Unauthenticated) as caught:
        group.step([umwelt.STEP])
    assert join.agent_id in str(caught.value) and sid in str(caught.value)
    with pytest.raises(ValueError):
        group.step([umwelt.STEP, umwelt.STEP])
    group.close()
    with pytest.raises(ValueError, match="transport"):
        umwelt.AgentGroup(client, transport="carrier pigeon")
