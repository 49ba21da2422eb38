"""umwelt.Client against real servers: typed calls, deadlines, errors as
exceptions with the gRPC code and the server's sentence, TLS, tokens,
recordings."""

import os
import secrets
import shutil
import subprocess
import time

import grpc
import pytest

import umwelt
from conftest import SOURCE_DIR, cli, server_bin, start_server


def test_server_info(client):
    info = client.server_info()
    assert info.protocol == "umwelt.v1" and info.protocol_revision >= 1
    assert "paper-8x10" in info.builtin_mazes
    assert info.limits.max_batch >= 1


def test_session_lifecycle(client):
    created = client.create_session(ticks=50, seed=3, name="lifecycle")
    info = created.session
    assert info.config.seed == 3 and info.config.tick_limit == 50
    assert (info.width, info.height) == (10, 8)
    assert created.watch_token == ""
    assert client.get_session(info.session_id).status == umwelt.WAITING
    assert info.session_id in [s.session_id for s in client.list_sessions()]
    only = client.list_sessions([info.session_id], omit_config=True)
    assert [s.session_id for s in only] == [info.session_id]
    assert not only[0].HasField("config")
    assert client.close_session(info.session_id).status == umwelt.CLOSED
    assert client.get_session(info.session_id).status == umwelt.CLOSED


def test_config_from_dict_and_fields(client):
    info = client.create_session({"tickLimit": 20, "maze": {"builtin": "open-8x10"}},
                                 seed=4, agents=2, clock="lockstep", deadline_ms=1000,
                                 food={"initial": 3}, rewards={"food": 2.5}).session
    assert info.config.tick_limit == 20 and info.config.maze.builtin == "open-8x10"
    assert info.config.agents == 2 and info.config.clock.deadline_ms == 1000
    assert info.config.food.initial == 3 and info.config.rewards.food == 2.5


def test_join_experiment_exactly_once_and_leave(client):
    sid = client.create_session(ticks=10, seed=1).session.session_id
    joined = client.join(sid, "scoped", scope=4, name="unary")
    assert joined.body.has_percept and joined.body.has_reward and joined.next_tick == 0
    assert joined.percept.packed.width > 0  # asked for packed percepts
    experiment = umwelt.v1.umwelt_pb2.Experiment(
        session_id=sid, agent_id=joined.agent_id, agent_token=joined.agent_token, tick=0,
        seq=1, experiment=umwelt.STEP)
    first = client.experiment(experiment)
    again = client.experiment(experiment)  # the same (tick, seq): the same Result
    assert first == again and first.tick == 0
    assert client.get_session(sid).tick == 1  # applied once
    score = client.leave(sid, joined.agent_id, joined.agent_token)
    assert score.steps + score.bumps == 1


def test_stream_ticks_until_the_end(client):
    sid = client.create_session(ticks=5, seed=2).session.session_id
    agent = umwelt.Agent(client, sid, "enactive")
    for _ in range(5):
        agent.experiment("step")
    with client.stream_ticks(sid, from_tick=0, wait=10) as ticks:
        kinds = [m.WhichOneof("event") for m in ticks]
    # A keyframe, the five ticks, the final state's keyframe, the end.
    assert kinds == ["keyframe"] + ["tick"] * 5 + ["keyframe", "end"]


def test_experiment_stream_batches_two_sessions(client):
    sids = [c.session.session_id for c in client.create_sessions([{"tickLimit": 5}] * 2)]
    joins = client.join_all(sids, "enactive")
    stream = client.experiment_stream(wait=10)
    request = umwelt.v1.umwelt_pb2.ExperimentStreamRequest()
    for j in joins:
        request.experiments.add(session_id=j.session_id, agent_id=j.agent_id,
                                agent_token=j.agent_token, tick=0, seq=1,
                                experiment=umwelt.TURN_LEFT)
    response = stream.exchange(request)
    stream.close()
    stream.close()
    assert [o.result.session_id for o in response.outcomes] == sids


def test_errors_carry_code_and_the_servers_sentence(client, server):
    missing = "s-0000-nosuch"
    with pytest.raises(umwelt.NotFound) as caught:
        client.get_session(missing)
    error = caught.value
    assert isinstance(error, umwelt.UmweltError)
    assert error.code == grpc.StatusCode.NOT_FOUND and error.call == "GetSession"
    result = subprocess.run([os.path.join(os.path.dirname(server.binary), "umwelt"),
                             "--server", server.address, "session", "show", missing],
                            capture_output=True, text=True, timeout=20, check=False)
    sentence = result.stderr.strip().split("NOT_FOUND: ", 1)[1]
    assert error.details == sentence
    assert str(error) == f"GetSession failed: NOT_FOUND: {sentence}"
    with pytest.raises(umwelt.InvalidArgument) as caught:
        client.create_session(maze="no-such-maze")
    assert "paper-8x10" in caught.value.details  # the known mazes are listed
    spec = umwelt.v1.world_pb2.BodySpec(scoped=umwelt.v1.world_pb2.ScopedBody(scope=0))
    sid = client.create_session(ticks=5).session.session_id
    with pytest.raises(umwelt.InvalidArgument):
        client.join(sid, spec)


@pytest.mark.parametrize("call, error", [
    (lambda: umwelt.Client("no-port"), ValueError),
    (lambda: umwelt.session_config(ticks=0), ValueError),
    (lambda: umwelt.session_config(seed=-1), ValueError),
    (lambda: umwelt.session_config(seed=1 << 64), ValueError),
    (lambda: umwelt.session_config(seed=1.5), TypeError),
    (lambda: umwelt.session_config(clock="sometimes"), ValueError),
    (lambda: umwelt.session_config(food={"bogus": 1}), ValueError),
    (lambda: umwelt.session_config(maze=""), TypeError),
    (lambda: umwelt.session_config({"noSuchField": 1}), ValueError),
    (lambda: umwelt.body_spec("winged"), ValueError),
    (lambda: umwelt.body_spec("scoped"), ValueError),
    (lambda: umwelt.body_spec("scoped", scope=-2), ValueError),
    (lambda: umwelt.body_spec("enactive", scope=2), ValueError),
    (lambda: umwelt.experiment_type("jump"), ValueError),
    (lambda: umwelt.experiment_type(7), ValueError),
    (lambda: umwelt.Client("127.0.0.1:1", timeout=0, check=False), ValueError),
    (lambda: umwelt.Client("127.0.0.1:1", tls_cert="x", check=False), ValueError),
    (lambda: umwelt.Client("127.0.0.1:1", tls_ca="/no/such/ca.crt", check=False), ValueError),
])
def test_bad_arguments_are_named(call, error):
    with pytest.raises(error) as caught:
        call()
    assert str(caught.value)


def test_unreachable_server_is_unavailable_at_once():
    started = time.monotonic()
    with pytest.raises(umwelt.Unavailable) as caught:
        umwelt.Client("127.0.0.1:1", timeout=5)
    assert caught.value.call == "GetServerInfo"
    assert time.monotonic() - started < 5


def test_closed_client_refuses_calls(server):
    c = umwelt.Client(server.address)
    c.close()
    c.close()
    with pytest.raises(umwelt.Cancelled):
        c.server_info()


@pytest.fixture(scope="module")
def pki(tmp_path_factory):
    if shutil.which("openssl") is None:
        pytest.skip("openssl is not installed")
    directory = tmp_path_factory.mktemp("pki")
    subprocess.run([os.path.join(SOURCE_DIR, "tests", "remote", "make_pki.sh"), str(directory)],
                   check=True, timeout=60)
    return directory


def test_tls_with_client_certificates(pki):
    server = start_server("--tls-cert", pki / "server.crt", "--tls-key", pki / "server.key",
                          "--tls-client-ca", pki / "ca.crt")
    try:
        with umwelt.Client(server.address, tls_ca=pki / "ca.crt", tls_cert=pki / "client.crt",
                           tls_key=pki / "client.key") as c:
            sid = c.create_session(ticks=3).session.session_id
            agent = umwelt.Agent(c, sid, "enactive")
            assert agent.experiment("step").tick == 0
        with open(pki / "ca.crt", "rb") as f:  # PEM bytes instead of a file name
            ca = f.read()
        with pytest.raises(umwelt.Unavailable):  # no client certificate
            umwelt.Client(server.address, tls_ca=ca, timeout=3)
        with pytest.raises(umwelt.Unavailable):  # a server signed by another CA
            umwelt.Client(server.address, tls_ca=pki / "other-ca.crt", timeout=3)
    finally:
        server.stop()


def test_admin_and_watch_tokens(tmp_path):
    token = secrets.token_hex(32)
    token_file = tmp_path / "admin.token"
    token_file.write_text(token + "\n")
    server = start_server("--admin-token-file", token_file)
    try:
        with umwelt.Client(server.address) as anonymous:
            with pytest.raises(umwelt.Unauthenticated):
                anonymous.create_session(ticks=3)
        with umwelt.Client(server.address, admin_token="f" * 64) as wrong:
            with pytest.raises(umwelt.PermissionDenied):
                wrong.create_session(ticks=3)
        admin = umwelt.Client(server.address, admin_token=umwelt.read_token_file(token_file))
        created = admin.create_session(ticks=3, watch_token=True)
        sid, watch = created.session.session_id, created.watch_token
        assert len(watch) == 32
        with umwelt.Client(server.address) as viewer:
            with pytest.raises(umwelt.Unauthenticated):
                viewer.stream_ticks(sid, wait=5).read()
            first = viewer.stream_ticks(sid, watch_token=watch, wait=5).read()
            assert first.HasField("keyframe")
        admin.close_session(sid)
        admin.close()
    finally:
        server.stop()


def test_recordings_list_and_stream(tmp_path, client):
    with pytest.raises(umwelt.FailedPrecondition):
        client.list_recordings()  # the module's server records nothing
    recording = umwelt.EmbeddedServer(server_bin(), record_dir=tmp_path / "rec")
    try:
        with umwelt.Client(recording.address) as c:
            sid = c.create_session(ticks=4, seed=8).session.session_id
            agent = umwelt.Agent(c, sid, "enactive")
            for _ in range(4):
                agent.experiment("turn_left")
            time.sleep(0.2)  # the recorder writes on a thread of its own
            names = [r.name for r in c.list_recordings()]
            name = next(n for n in names if sid in n)
            kinds = [m.WhichOneof("event") for m in c.stream_recording(name, wait=10)]
            assert kinds[0] == "keyframe" and kinds.count("tick") == 4 and kinds[-1] == "end"
            with pytest.raises(umwelt.InvalidArgument):
                c.stream_recording("../etc/passwd").read()
    finally:
        recording.stop()


def test_cli_sees_what_the_client_made(client, server):
    sid = client.create_session(ticks=7, seed=5, name="seen by the CLI").session.session_id
    assert sid in cli(server.address, "session", "show", sid)
