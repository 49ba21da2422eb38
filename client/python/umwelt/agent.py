"""Agents: joining, exactly-once experiments and resumption (docs/agents.md).

    with umwelt.Client(address) as client:
        agent = umwelt.Agent(client, session_id, "scoped", scope=4)
        result = agent.experiment("step")      # the Result of the open tick
        while result.status == umwelt.RUNNING:
            result = agent.experiment(choose(result))
        agent.leave()

An experiment is sent for the agent's open tick with the next seq. When the
connection breaks (UNAVAILABLE), the call is made again on a new stream
after a backoff (0.2 s, doubling, at most 2 s; `reconnects` attempts in a
row) with the same (tick, seq): the server applies it once and answers with
the same Result. An agent that was late (its tick resolved without it) catches up
with the open tick, counting the ticks it missed. AgentGroup does the same
for several agents, all their experiments in one request.
"""

from __future__ import annotations

import logging
import time

import grpc

from umwelt import errors
from umwelt._proto import umwelt_pb2, world_pb2
from umwelt.config import check_float, check_int

__all__ = ["Agent", "AgentGroup", "Seat", "experiment_type", "WAITING", "RUNNING",
           "TRUNCATED", "CLOSED", "STEP", "TURN_LEFT", "TURN_RIGHT", "status_name"]

log = logging.getLogger("umwelt")

STEP, TURN_LEFT, TURN_RIGHT = (world_pb2.EXPERIMENT_TYPE_STEP, world_pb2.EXPERIMENT_TYPE_TURN_LEFT,
                               world_pb2.EXPERIMENT_TYPE_TURN_RIGHT)
WAITING, RUNNING, TRUNCATED, CLOSED = (world_pb2.EPISODE_STATUS_WAITING,
                                       world_pb2.EPISODE_STATUS_RUNNING,
                                       world_pb2.EPISODE_STATUS_TRUNCATED,
                                       world_pb2.EPISODE_STATUS_CLOSED)
_NAMES = {"step": STEP, "turn_left": TURN_LEFT, "turn_right": TURN_RIGHT}
_FAILED_PRECONDITION = grpc.StatusCode.FAILED_PRECONDITION.value[0]


def status_name(status: int) -> str:
    """"RUNNING" for EPISODE_STATUS_RUNNING, and so on."""
    name = world_pb2.EpisodeStatus.Name(status) if status in world_pb2.EpisodeStatus.values() \
        else f"status {status}"
    return name.replace("EPISODE_STATUS_", "")


def experiment_type(kind) -> int:
    """The ExperimentType number of "step", "turn_left", "turn_right" or of
    a number 1 ... 3; ValueError otherwise."""
    if isinstance(kind, str):
        if kind in _NAMES:
            return _NAMES[kind]
    elif not isinstance(kind, bool):
        try:
            number = int(kind)
        except (TypeError, ValueError):
            number = None
        if number in (STEP, TURN_LEFT, TURN_RIGHT) and number == kind:
            return number
    raise ValueError(f"experiment must be 'step', 'turn_left', 'turn_right' or an "
                     f"ExperimentType number 1 ... 3, not {kind!r}")


class Seat:
    """One joined agent: its credentials and where it stands (the open tick,
    the last seq used, the episode status, the ticks it missed). Made from a
    JoinResponse; belongs to one AgentGroup at a time."""

    __slots__ = ("session_id", "agent_id", "token", "tick", "seq", "status", "missed",
                 "tick_limit", "join")

    def __init__(self, join):
        self.join = join
        self.session_id = join.session_id
        self.agent_id = join.agent_id
        self.token = join.agent_token
        self.tick = join.next_tick
        self.seq = 0
        self.status = join.status
        self.missed = 0
        self.tick_limit = join.tick_limit

    @property
    def ended(self) -> bool:
        return self.status in (TRUNCATED, CLOSED)

    def describe(self, tick=None) -> str:
        return f"for tick {self.tick if tick is None else tick} of {self.agent_id} in " \
               f"{self.session_id}"


class AgentGroup:
    """Several joined agents, in one session or in many, stepped together:
    step() sends one experiment for each in ONE ExperimentStream request and
    returns their Results in the same order, exactly once, resuming after a
    lost connection (see the module's doc). Batch the agents whose
    experiments resolve together: the response comes when all are answered.

    client: the umwelt.Client (borrowed; it must outlive the group). wait:
    the longest wait for one response, seconds; reconnects: broken streams
    re-opened in a row before giving up; alive: called before each
    reconnection, False raises ServerExited at once (an embedded server that
    died). transport: "auto" sends a step of one experiment as the unary
    Experiment call (the same semantics; Python's gRPC serves it on the
    calling thread, about twice as fast as a stream round trip) and larger
    steps on the stream; "stream" sends every step on the stream. The group
    owns its stream: close() ends it (harmless twice). Not thread-safe: one
    thread steps a group.
    """

    def __init__(self, client, seats=(), *, wait: float = 120.0, reconnects: int = 5,
                 backoff: float = 0.1, max_backoff: float = 2.0, lifetime: float = 3600.0,
                 alive=None, transport: str = "auto"):
        if transport not in ("auto", "stream"):
            raise ValueError(f"transport must be 'auto' or 'stream', not {transport!r}")
        self._unary = transport == "auto"
        self._client = client
        self._seats = list(seats)
        self.wait = check_float("wait", wait, 0.0, None, low_open=True)
        self.max_reconnects = check_int("reconnects", reconnects, 0)
        self._backoff = check_float("backoff", backoff, 0.1)
        self._max_backoff = check_float("max_backoff", max_backoff, self._backoff)
        self._lifetime = check_float("lifetime", lifetime, 1.0)
        self._alive = alive
        self._stream = None
        self._opened = 0.0
        self._full = None  # the request for every seat, refilled each step
        self.reconnects = 0  # streams re-opened after a break, in all

    @property
    def seats(self) -> list:
        """The seats, in the order of step()'s experiments (a copy)."""
        return list(self._seats)

    @seats.setter
    def seats(self, seats) -> None:
        self._seats = list(seats)
        self._full = None

    def add(self, seat: Seat) -> int:
        """Adds a seat; its index."""
        self._seats.append(seat)
        self._full = None
        return len(self._seats) - 1

    def replace(self, index: int, seat: Seat) -> None:
        """Puts `seat` in place of seat `index` (an agent of a new session)."""
        self._seats[index] = seat
        self._full = None

    def step(self, experiments, indices=None) -> list:
        """One experiment (ExperimentType numbers) for each seat, or for the
        seats at `indices`, in one request; their Results in that order.
        Raises SessionEnded for a seat whose session has ended, and the
        UmweltError of any other refusal, naming the agent."""
        seats = self._seats if indices is None else [self._seats[i] for i in indices]
        if len(experiments) != len(seats):
            raise ValueError(f"{len(experiments)} experiments for {len(seats)} agents")
        request = self._request(seats, experiments, indices is None)
        results = [None] * len(seats)
        pending = list(range(len(seats)))
        while True:
            response = self._exchange(request)
            late = []
            for j, outcome in zip(pending, response.outcomes):
                if outcome.HasField("result"):
                    result = outcome.result
                    seat = seats[j]
                    seat.tick = result.tick + 1
                    seat.status = result.status
                    results[j] = result
                else:
                    self._refused(seats[j], outcome.error)
                    late.append(j)
            if not late:
                return results
            pending = late
            request = self._partial([seats[j] for j in late], [experiments[j] for j in late])

    # --- requests ---------------------------------------------------------

    def _request(self, seats, experiments, full: bool):
        if not full:
            return self._partial(seats, experiments)
        if self._full is None:
            self._full = umwelt_pb2.ExperimentStreamRequest()
            for seat in seats:
                self._full.experiments.add(session_id=seat.session_id, agent_id=seat.agent_id,
                                           agent_token=seat.token)
        for message, seat, kind in zip(self._full.experiments, seats, experiments):
            seat.seq += 1
            message.tick = seat.tick
            message.seq = seat.seq
            message.experiment = kind
        return self._full

    @staticmethod
    def _partial(seats, experiments):
        request = umwelt_pb2.ExperimentStreamRequest()
        for seat, kind in zip(seats, experiments):
            seat.seq += 1
            request.experiments.add(session_id=seat.session_id, agent_id=seat.agent_id,
                                    agent_token=seat.token, tick=seat.tick, seq=seat.seq,
                                    experiment=kind)
        return request

    # --- the stream, resumption -------------------------------------------

    def _exchange(self, request):
        if self._unary and len(request.experiments) == 1:
            return self._exchange_unary(request)
        failures = 0
        while True:
            if self._stream is None:
                self._stream = self._client.experiment_stream(wait=self.wait,
                                                              lifetime=self._lifetime)
                self._opened = time.monotonic()
            try:
                response = self._stream.exchange(request)
            except errors.UmweltError as error:
                self._stream = None
                if self._renewable(error):
                    continue
                failures = self._before_retry(error, failures, request)
                continue
            if len(response.outcomes) != len(request.experiments):
                raise errors.UmweltError("ExperimentStream", grpc.StatusCode.UNKNOWN,
                                         f"{len(request.experiments)} experiments answered with "
                                         f"{len(response.outcomes)} outcomes")
            return response

    def _exchange_unary(self, request):
        """The response the stream would give to `request` (one
        experiment), from the unary Experiment call."""
        experiment = request.experiments[0]
        response = umwelt_pb2.ExperimentStreamResponse()
        failures = 0
        while True:
            try:
                result = self._client.experiment(experiment, timeout=self.wait)
                response.outcomes.add().result.CopyFrom(result)
                return response
            except errors.Unavailable as error:
                failures = self._before_retry(error, failures, request)
            except errors.DeadlineExceeded:
                raise errors.DeadlineExceeded(
                    "Experiment", grpc.StatusCode.DEADLINE_EXCEEDED,
                    f"no answer within {self.wait:g} s (the wait for one result)",
                    f"for tick {experiment.tick} of {experiment.agent_id} in "
                    f"{experiment.session_id}") from None
            except errors.UmweltError as error:  # a refusal, as the stream reports it
                outcome = response.outcomes.add()
                outcome.error.code = error.code.value[0]
                outcome.error.message = error.details
                return response

    def _renewable(self, error) -> bool:
        """A stream that reached its own deadline (lifetime) is replaced at
        once, without counting as a failure."""
        return (error.code == grpc.StatusCode.DEADLINE_EXCEEDED
                and time.monotonic() - self._opened >= 0.99 * self._lifetime)

    def _before_retry(self, error, failures, request) -> int:
        """Sleeps before the next attempt, or raises `error` (or
        ServerExited) when there is none."""
        if error.code != grpc.StatusCode.UNAVAILABLE:
            raise error
        if self._alive is not None and not self._alive():
            raise errors.ServerExited("ExperimentStream",
                                      f"the server has exited ({error.details})") from error
        if failures >= self.max_reconnects:
            raise error
        failures += 1
        self.reconnects += 1
        delay = min(self._backoff * 2 ** failures, self._max_backoff)
        first = request.experiments[0]
        what = (f"tick {first.tick} seq {first.seq}" if len(request.experiments) == 1
                else f"{len(request.experiments)} experiments (tick {first.tick} seq {first.seq} "
                     f"of {first.agent_id} first)")
        log.warning("stream lost (%s: %s); re-sending %s in %g s (attempt %d of %d)",
                    error.code.name, error.details, what, delay, failures, self.max_reconnects)
        time.sleep(delay)
        return failures

    def _refused(self, seat: Seat, error) -> None:
        """Catches `seat` up when its tick resolved without it (returns, to
        send again for the open tick); raises otherwise."""
        context = seat.describe()
        if error.code != _FAILED_PRECONDITION:
            raise errors.from_code("Experiment", error.code, error.message, context)
        info = self._client.get_session(seat.session_id)
        if info.status in (TRUNCATED, CLOSED):
            seat.status = info.status
            raise errors.SessionEnded("Experiment", error.message, status_name(info.status),
                                      context)
        if info.status == RUNNING and info.tick > seat.tick:
            seat.missed += info.tick - seat.tick
            seat.tick = info.tick
            return
        raise errors.from_code("Experiment", error.code, error.message, context)

    def close(self) -> None:
        """Ends the stream; harmless when closed already."""
        if self._stream is not None:
            self._stream.close()
            self._stream = None


class Agent:
    """One agent in one session: joins at construction, then experiment()
    sends one experiment for its open tick and returns the Result, exactly
    once, resuming after a lost connection and catching up after a missed
    tick (see the module's doc).

    client: the umwelt.Client (borrowed; it must outlive the agent). body:
    "enactive", "scoped" (with scope) or a BodySpec; wait, reconnects,
    alive and transport as for AgentGroup. The agent owns its
    stream; leave() removes its body (then close() the stream), close() does
    both and is harmless twice. Not thread-safe: one thread uses an agent.
    """

    def __init__(self, client, session_id: str, body="enactive", *, scope: float | None = None,
                 packed_percept: bool = True, name: str = "", wait: float = 120.0,
                 reconnects: int = 5, alive=None, transport: str = "auto"):
        self._client = client
        self.join_response = client.join(session_id, body, scope=scope,
                                         packed_percept=packed_percept, name=name)
        self._seat = Seat(self.join_response)
        self._group = AgentGroup(client, [self._seat], wait=wait, reconnects=reconnects,
                                 alive=alive, transport=transport)
        self._left = False

    @property
    def session_id(self) -> str:
        return self._seat.session_id

    @property
    def agent_id(self) -> str:
        return self._seat.agent_id

    @property
    def tick(self) -> int:
        """The open tick: the one the next experiment is for."""
        return self._seat.tick

    @property
    def seq(self) -> int:
        """The seq of the last experiment sent."""
        return self._seat.seq

    @property
    def status(self) -> int:
        """The episode status after the last result (EpisodeStatus number)."""
        return self._seat.status

    @property
    def missed(self) -> int:
        """Ticks that resolved without this agent's experiment."""
        return self._seat.missed

    @property
    def reconnects(self) -> int:
        """Broken streams re-opened so far."""
        return self._group.reconnects

    def experiment(self, kind):
        """Sends `kind` ("step", "turn_left", "turn_right" or an
        ExperimentType number) for the open tick; its Result. Raises
        SessionEnded once the session has ended, UmweltError otherwise."""
        return self._group.step([experiment_type(kind)])[0]

    def leave(self, *, timeout: float | None = None):
        """Leave: the body leaves the session; its AgentScore, or None when
        it has left already."""
        if self._left:
            return None
        self._left = True
        self._group.close()
        return self._client.leave(self._seat.session_id, self._seat.agent_id, self._seat.token,
                                  timeout=timeout)

    def close(self) -> None:
        """Leaves (best effort: a failure is ignored) and ends the stream."""
        try:
            self.leave()
        except errors.UmweltError:
            pass
        self._group.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
