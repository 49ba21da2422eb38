"""A connection to an Umwelt server with one typed method per RPC.

    with umwelt.Client("127.0.0.1:50051") as client:
        created = client.create_session(ticks=300, seed=7)
        joined = client.join(created.session.session_id, "scoped", scope=4)
        for message in client.stream_ticks(created.session.session_id):
            ...

Every unary call has a deadline (`timeout`, default 10 s, per client or per
call). Streams bound each wait for a message instead (umwelt.streams).
Failures raise umwelt.UmweltError subclasses carrying the gRPC code and the
server's sentence. Messages are the generated umwelt.v1 types
(umwelt.v1.umwelt_pb2 and friends).
"""

from __future__ import annotations

import os

import grpc
import grpc.experimental

from umwelt import errors
from umwelt._proto import recording_pb2, recording_pb2_grpc, umwelt_pb2, umwelt_pb2_grpc
from umwelt.config import body_spec, check_float, check_int, session_config
from umwelt.streams import ExperimentStream, TickStream

__all__ = ["Client", "PROTOCOL", "PROTOCOL_REVISION", "read_token_file"]

PROTOCOL = "umwelt.v1"
# The protocol revision this package was written against (list_sessions'
# session_ids and omit_config need 2; everything else 1).
PROTOCOL_REVISION = 1
_MAX_MESSAGE = 256 * 1024 * 1024
# A client that handles broken connections itself reconnects soon: 100 ms
# to 1 s apart instead of gRPC's default backoff (1 s, growing to 120 s).
_CHANNEL_OPTIONS = (
    ("grpc.max_receive_message_length", _MAX_MESSAGE),
    ("grpc.initial_reconnect_backoff_ms", 100),
    ("grpc.min_reconnect_backoff_ms", 100),
    ("grpc.max_reconnect_backoff_ms", 1000),
    # Server-streaming calls (StreamTicks, StreamRecording) read on the
    # reading thread itself rather than through gRPC's channel thread: a
    # third fewer thread switches per message, which an env watching its
    # session pays every step. A watchdog still bounds each read.
    (grpc.experimental.ChannelOptions.SingleThreadedUnaryStream, 1),
)


def _pem(argument: str, value, marker: bytes) -> bytes:
    """PEM bytes from bytes, PEM text or a file name; ValueError naming the
    argument when it cannot be read or holds no `marker`."""
    if isinstance(value, (bytes, bytearray)):
        data = bytes(value)
    elif isinstance(value, (str, os.PathLike)):
        text = os.fspath(value)
        if text.lstrip().startswith("-----BEGIN"):
            data = text.encode()
        else:
            try:
                with open(text, "rb") as f:
                    data = f.read()
            except OSError as error:
                raise ValueError(f"{argument} {text}: {error.strerror}") from None
    else:
        raise TypeError(f"{argument} must be PEM bytes, PEM text or a file name, "
                        f"not {type(value).__name__}")
    if marker not in data:
        raise ValueError(f"{argument}: holds no PEM {marker.decode().strip('-')}")
    return data


def _token(argument: str, value) -> str | None:
    if value is None:
        return None
    if not isinstance(value, str) or not value.strip() or any(c.isspace() for c in value.strip()):
        raise ValueError(f"{argument} must be a non-empty token without spaces")
    return value.strip()


def read_token_file(path) -> str:
    """The token held by a file (an admin or watch token file), stripped;
    ValueError naming the file when it cannot be read or is empty."""
    try:
        with open(path, encoding="utf-8") as f:
            token = f.read().strip()
    except OSError as error:
        raise ValueError(f"{path}: {error.strerror}") from None
    if not token:
        raise ValueError(f"{path}: the file holds no token")
    return token


def _timeout(argument: str, value) -> float:
    return check_float(argument, value, 0.0, None, low_open=True)


class Client:
    """A connection to one Umwelt server and its typed calls.

    target: "HOST:PORT". TLS: tls_ca (the CA the server's certificate must
    chain to: PEM bytes or text, or a file name; tls=True without it uses
    the system's roots), tls_cert and tls_key (a client certificate, for
    servers that ask for one), tls_server_name (the name to check instead
    of HOST). Tokens: admin_token (sent with create_session, close_session,
    list_recordings), watch_token (sent with stream_ticks and
    stream_recording; default: the admin token). timeout: the deadline of
    each unary call in seconds. check: call GetServerInfo now and refuse a
    server that does not speak umwelt.v1.

    The client owns its channel: close() (or leaving a `with` block) closes
    it, which ends every stream made from it. Its methods may be called from
    any thread; each stream it returns belongs to one thread.
    """

    def __init__(self, target: str = "127.0.0.1:50051", *, tls: bool | None = None,
                 tls_ca=None, tls_cert=None, tls_key=None, tls_server_name: str | None = None,
                 admin_token: str | None = None, watch_token: str | None = None,
                 timeout: float = 10.0, check: bool = True):
        if not isinstance(target, str) or ":" not in target or not target.rsplit(":", 1)[1]:
            raise ValueError(f"target must be 'HOST:PORT', not {target!r}")
        self.target = target
        self.timeout = _timeout("timeout", timeout)
        self._admin = _token("admin_token", admin_token)
        self._watch = _token("watch_token", watch_token) or self._admin
        self._channel = self._make_channel(tls, tls_ca, tls_cert, tls_key, tls_server_name)
        self._server = umwelt_pb2_grpc.ServerServiceStub(self._channel)
        self._sessions = umwelt_pb2_grpc.SessionServiceStub(self._channel)
        self._agents = umwelt_pb2_grpc.AgentServiceStub(self._channel)
        self._recordings = recording_pb2_grpc.RecordingServiceStub(self._channel)
        self._closed = False
        if check:
            try:
                self.check_server()
            except BaseException:
                self.close()
                raise

    def _make_channel(self, tls, ca, cert, key, server_name):
        if (cert is None) != (key is None):
            raise ValueError("tls_cert and tls_key go together")
        if tls is None:
            tls = ca is not None or cert is not None
        if not tls:
            if server_name is not None:
                raise ValueError("tls_server_name needs TLS (tls_ca or tls=True)")
            return grpc.insecure_channel(self.target, options=_CHANNEL_OPTIONS)
        credentials = grpc.ssl_channel_credentials(
            root_certificates=None if ca is None else _pem("tls_ca", ca, b"-----BEGIN CERTIFICATE-----"),
            private_key=None if key is None else _pem("tls_key", key, b"PRIVATE KEY-----"),
            certificate_chain=None if cert is None else _pem("tls_cert", cert,
                                                             b"-----BEGIN CERTIFICATE-----"))
        options = list(_CHANNEL_OPTIONS)
        if server_name is not None:
            options.append(("grpc.ssl_target_name_override", str(server_name)))
        return grpc.secure_channel(self.target, credentials, options=options)

    # --- plumbing ---------------------------------------------------------

    def _unary(self, name: str, method, request, timeout=None, metadata=()):
        if self._closed:
            raise errors.Cancelled(name, grpc.StatusCode.CANCELLED, "the client is closed")
        timeout = self.timeout if timeout is None else _timeout("timeout", timeout)
        try:
            return method(request, timeout=timeout, metadata=metadata)
        except grpc.RpcError as error:
            raise errors.from_rpc_error(name, error) from None

    def _unary_many(self, name: str, method, requests, timeout=None, metadata=()):
        """The responses to `requests`, all sent before the first answer is
        awaited (gRPC futures): one round trip's wait for many calls."""
        if self._closed:
            raise errors.Cancelled(name, grpc.StatusCode.CANCELLED, "the client is closed")
        timeout = self.timeout if timeout is None else _timeout("timeout", timeout)
        futures = [method.future(r, timeout=timeout, metadata=metadata) for r in requests]
        try:
            return [f.result() for f in futures]
        except grpc.RpcError as error:
            for f in futures:
                f.cancel()
            raise errors.from_rpc_error(name, error) from None

    @staticmethod
    def _bearer(token):
        return (("authorization", f"Bearer {token}"),) if token else ()

    # --- ServerService ----------------------------------------------------

    def server_info(self, *, timeout: float | None = None) -> umwelt_pb2.GetServerInfoResponse:
        """GetServerInfo: versions, capabilities, built-in mazes, limits."""
        return self._unary("GetServerInfo", self._server.GetServerInfo,
                           umwelt_pb2.GetServerInfoRequest(), timeout)

    def check_server(self) -> umwelt_pb2.GetServerInfoResponse:
        """server_info(), refusing (FailedPrecondition) a server that does
        not speak umwelt.v1 at PROTOCOL_REVISION or later."""
        info = self.server_info()
        if info.protocol != PROTOCOL or info.protocol_revision < PROTOCOL_REVISION:
            raise errors.FailedPrecondition(
                "GetServerInfo", grpc.StatusCode.FAILED_PRECONDITION,
                f"the server at {self.target} speaks {info.protocol!r} revision "
                f"{info.protocol_revision}; this client needs {PROTOCOL!r} revision "
                f"{PROTOCOL_REVISION} or later")
        return info

    # --- SessionService ---------------------------------------------------

    def create_session(self, config=None, *, timeout: float | None = None,
                       **fields) -> umwelt_pb2.CreateSessionResponse:
        """CreateSession from `config` (a SessionConfig or its JSON dict) and
        the keyword fields of umwelt.session_config (ticks=, seed=, agents=,
        maze=, clock=, …). Returns the response: .session (the SessionInfo,
        every default filled in) and .watch_token (for watch_token=True)."""
        request = umwelt_pb2.CreateSessionRequest(config=session_config(config, **fields))
        return self._unary("CreateSession", self._sessions.CreateSession, request, timeout,
                           self._bearer(self._admin))

    def create_sessions(self, configs, *, timeout: float | None = None) -> list:
        """CreateSession for each config (SessionConfig or JSON dict), the
        calls in flight together; their CreateSessionResponses in order. On
        a failure, sessions already made are left as they are."""
        requests = [umwelt_pb2.CreateSessionRequest(config=session_config(c)) for c in configs]
        return self._unary_many("CreateSession", self._sessions.CreateSession, requests,
                                timeout, self._bearer(self._admin))

    def get_session(self, session_id: str, *, timeout: float | None = None):
        """GetSession: the SessionInfo (status, tick, agents and scores)."""
        return self._unary("GetSession", self._sessions.GetSession,
                           umwelt_pb2.GetSessionRequest(session_id=_id("session_id", session_id)),
                           timeout).session

    def list_sessions(self, session_ids=None, *, omit_config: bool = False,
                      timeout: float | None = None) -> list:
        """ListSessions: every session's SessionInfo, oldest first, or only
        those of `session_ids` in that order (protocol revision 2)."""
        ids = [] if session_ids is None else [_id("session_ids[]", s) for s in session_ids]
        request = umwelt_pb2.ListSessionsRequest(session_ids=ids, omit_config=bool(omit_config))
        return list(self._unary("ListSessions", self._sessions.ListSessions, request,
                                timeout).sessions)

    def close_session(self, session_id: str, *, timeout: float | None = None):
        """CloseSession: ends the session (CLOSED); its SessionInfo."""
        request = umwelt_pb2.CloseSessionRequest(session_id=_id("session_id", session_id))
        return self._unary("CloseSession", self._sessions.CloseSession, request, timeout,
                           self._bearer(self._admin)).session

    def stream_ticks(self, session_id: str, from_tick: int | None = None, *,
                     watch_token: str | None = None, wait: float | None = None,
                     timeout: float | None = None) -> TickStream:
        """StreamTicks: a TickStream of StreamTicksResponse (a keyframe, then
        every tick, keyframes every keyframe_interval ticks, and a StreamEnd).
        wait: the longest wait for one message (None: unbounded); timeout:
        the deadline of the whole call (None: none)."""
        request = umwelt_pb2.StreamTicksRequest(session_id=_id("session_id", session_id))
        if from_tick is not None:
            request.from_tick = check_int("from_tick", from_tick, 0)
        token = _token("watch_token", watch_token) or self._watch
        return self._stream("StreamTicks", self._sessions.StreamTicks, request, token, wait,
                            timeout)

    # --- AgentService -----------------------------------------------------

    def join(self, session_id: str, body="enactive", *, scope: float | None = None,
             packed_percept: bool = True, name: str = "", timeout: float | None = None):
        """Join: places a body ("enactive", or "scoped" with `scope`, or a
        BodySpec) in the session. The JoinResponse holds agent_id,
        agent_token (keep it secret), the body's description, next_tick,
        tick_limit, the first percept of a scoped body, and the status."""
        if not isinstance(name, str) or len(name) > 200:
            raise ValueError(f"name must be a string of at most 200 characters, not {name!r}")
        request = umwelt_pb2.JoinRequest(
            session_id=_id("session_id", session_id), name=name,
            body=body_spec(body, scope=scope, packed_percept=packed_percept))
        return self._unary("Join", self._agents.Join, request, timeout)

    def join_all(self, session_ids, body="enactive", *, scope: float | None = None,
                 packed_percept: bool = True, name: str = "",
                 timeout: float | None = None) -> list:
        """Join one body of the same kind in each session, the calls in
        flight together; their JoinResponses in order."""
        if not isinstance(name, str) or len(name) > 200:
            raise ValueError(f"name must be a string of at most 200 characters, not {name!r}")
        spec = body_spec(body, scope=scope, packed_percept=packed_percept)
        requests = [umwelt_pb2.JoinRequest(session_id=_id("session_ids[]", s), name=name,
                                           body=spec) for s in session_ids]
        return self._unary_many("Join", self._agents.Join, requests, timeout)

    def leave(self, session_id: str, agent_id: str, agent_token: str, *,
              timeout: float | None = None):
        """Leave: removes the agent's body; its AgentScore."""
        request = umwelt_pb2.LeaveRequest(session_id=session_id, agent_id=agent_id,
                                          agent_token=agent_token)
        return self._unary("Leave", self._agents.Leave, request, timeout).score

    def experiment(self, experiment, *, timeout: float | None = None):
        """The unary Experiment: `experiment` is a umwelt.v1.Experiment; the
        Result when its tick resolves. The deadline must allow for the
        lockstep deadline; after DeadlineExceeded send the same (tick, seq)
        again to get its answer."""
        return self._unary("Experiment", self._agents.Experiment,
                           umwelt_pb2.ExperimentRequest(experiment=experiment), timeout).result

    def experiment_stream(self, *, wait: float | None = 120.0,
                          lifetime: float | None = 3600.0) -> ExperimentStream:
        """A new ExperimentStream: batches of experiments in, one response
        per request out. wait: the longest wait for one response; lifetime:
        the deadline of the call (open a new one after it)."""
        if self._closed:
            raise errors.Cancelled("ExperimentStream", grpc.StatusCode.CANCELLED,
                                   "the client is closed")
        return ExperimentStream(self._agents, wait=wait, lifetime=lifetime)

    # --- RecordingService -------------------------------------------------

    def list_recordings(self, *, timeout: float | None = None) -> list:
        """ListRecordings: the RecordingSummary of every recording in the
        server's --record-dir (FailedPrecondition with --no-record)."""
        return list(self._unary("ListRecordings", self._recordings.ListRecordings,
                                recording_pb2.ListRecordingsRequest(), timeout,
                                self._bearer(self._admin)).recordings)

    def stream_recording(self, name: str, from_tick: int | None = None, *,
                         wait: float | None = None,
                         timeout: float | None = None) -> TickStream:
        """StreamRecording: a TickStream of the recording's messages, as
        StreamTicks sent them live."""
        request = recording_pb2.StreamRecordingRequest(name=_id("name", name))
        if from_tick is not None:
            request.from_tick = check_int("from_tick", from_tick, 0)
        return self._stream("StreamRecording", self._recordings.StreamRecording, request,
                            self._watch, wait, timeout)

    def _stream(self, name, method, request, token, wait, timeout) -> TickStream:
        if self._closed:
            raise errors.Cancelled(name, grpc.StatusCode.CANCELLED, "the client is closed")
        if wait is not None:
            wait = _timeout("wait", wait)
        if timeout is not None:
            timeout = _timeout("timeout", timeout)
        return TickStream(name, method(request, timeout=timeout, metadata=self._bearer(token)),
                          wait)

    # --- lifetime ---------------------------------------------------------

    @property
    def channel(self) -> grpc.Channel:
        """The gRPC channel, for stubs of one's own (borrowed)."""
        return self._channel

    def close(self) -> None:
        """Closes the channel; harmless when closed already."""
        if not self._closed:
            self._closed = True
            self._channel.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __repr__(self):
        return f"umwelt.Client({self.target!r})"


def _id(argument: str, value) -> str:
    if not isinstance(value, str) or not value:
        raise ValueError(f"{argument} must be a non-empty string, not {value!r}")
    return value
