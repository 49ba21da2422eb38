"""The streaming calls: ExperimentStream (bidirectional) and the tick streams
(StreamTicks, StreamRecording), each wait for a message bounded.

gRPC's Python streams have no timeout per message, only a deadline for the
whole call. A stream that lasts an episode needs a bound on each wait
instead (docs/agents.md, "Errors and deadlines"), so every stream here
registers with one watchdog thread, which cancels a call whose current wait
has passed its bound; the waiting thread then raises DeadlineExceeded. The
hot path only writes two attributes.
"""

from __future__ import annotations

import queue
import threading
import time
import weakref

import grpc

from umwelt import errors

_END = object()


class _Watchdog:
    """One daemon thread that cancels the calls of streams whose current wait
    has lasted longer than its bound. Thread-safe."""

    PERIOD_S = 0.05

    def __init__(self):
        self._streams = weakref.WeakSet()
        self._lock = threading.Lock()
        self._thread = None

    def watch(self, stream) -> None:
        with self._lock:
            self._streams.add(stream)
            if self._thread is None:
                self._thread = threading.Thread(target=self._run, name="umwelt-watchdog",
                                                daemon=True)
                self._thread.start()

    def _run(self) -> None:
        while True:
            time.sleep(self.PERIOD_S)
            now = time.monotonic()
            with self._lock:
                streams = list(self._streams)
            for stream in streams:
                stream._expire_if_overdue(now)  # pylint: disable=protected-access


_WATCHDOG = _Watchdog()


class _BoundedWaits:
    """The part of a stream the watchdog checks: when its current wait
    started, and for how long it may last."""

    def _init_waits(self):
        self._wait_until = None  # monotonic time; None while not waiting
        self._expired = False
        self._call = None
        _WATCHDOG.watch(self)

    def _expire_if_overdue(self, now: float) -> None:
        until = self._wait_until
        call = self._call
        if until is not None and now > until and call is not None:
            self._expired = True
            call.cancel()


class ExperimentStream(_BoundedWaits):
    """One AgentService.ExperimentStream call. Each send() is one request
    (one or more experiments, of any agents and sessions); the server answers
    each request with one response, in order, so requests may be pipelined
    and receive() returns the responses in the order sent.

    A broken stream raises the UmweltError of its gRPC code (UNAVAILABLE for
    a lost connection) from receive(); a wait longer than `wait` seconds
    raises DeadlineExceeded and ends the call. After either, open a new
    stream and send the unanswered experiments again with the same (tick,
    seq): the server applies each once (AgentGroup does this).

    Owned by its caller; not thread-safe: one thread sends and receives.
    close() ends the call; closing twice is harmless.
    """

    def __init__(self, stub, *, wait: float | None, lifetime: float | None, metadata=()):
        self._closed = True  # until the call exists
        self._init_waits()
        self._wait = wait
        self._requests = queue.SimpleQueue()
        self._call = stub.ExperimentStream(iter(self._requests.get, _END), timeout=lifetime,
                                           metadata=metadata)
        self._closed = False

    def send(self, request) -> None:
        """Queues one ExperimentStreamRequest. The message must not change
        until its response has been received."""
        if self._closed:
            raise errors.Cancelled("ExperimentStream", grpc.StatusCode.CANCELLED,
                                   "the stream was closed")
        self._requests.put(request)

    def receive(self, wait: float | None = None):
        """The next ExperimentStreamResponse. `wait`: the longest wait in
        seconds (default: the stream's)."""
        limit = self._wait if wait is None else wait
        self._wait_until = None if limit is None else time.monotonic() + limit
        try:
            return next(self._call)
        except StopIteration:
            self.close()
            raise errors.Unavailable("ExperimentStream", grpc.StatusCode.UNAVAILABLE,
                                     "the server ended the stream before answering") from None
        except grpc.RpcError as error:
            self.close()
            if self._expired:
                raise errors.DeadlineExceeded(
                    "ExperimentStream", grpc.StatusCode.DEADLINE_EXCEEDED,
                    f"no answer within {limit:g} s (the wait for one result)") from None
            raise errors.from_rpc_error("ExperimentStream", error) from None
        finally:
            self._wait_until = None

    def exchange(self, request, wait: float | None = None):
        """send() then receive(): the response to `request`."""
        self.send(request)
        return self.receive(wait)

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self._requests.put(_END)
            self._call.cancel()

    def __del__(self):
        self.close()


class TickStream(_BoundedWaits):
    """A server-streaming call of StreamTicksResponse or
    StreamRecordingResponse messages: iterate it, or read(wait) one message
    at a time. Iteration ends at the end of the stream; a failed call raises
    its UmweltError; a wait longer than its bound raises DeadlineExceeded.

    Owned by its caller; one thread reads it. close() (or leaving a `with`
    block) cancels the call; closing twice is harmless.
    """

    def __init__(self, name: str, call, wait: float | None):
        self._closed = True  # until the call is kept
        self._init_waits()
        self._name = name
        self._call = call
        self._wait = wait
        self._closed = False

    def __iter__(self):
        return self

    def __next__(self):
        message = self.read()
        if message is None:
            raise StopIteration
        return message

    def read(self, wait: float | None = None):
        """The next message, or None at the end of the stream. `wait`: the
        longest wait in seconds (default: the stream's; None: unbounded)."""
        if self._closed:
            return None
        limit = self._wait if wait is None else wait
        self._wait_until = None if limit is None else time.monotonic() + limit
        try:
            return next(self._call)
        except StopIteration:
            self._closed = True
            return None
        except grpc.RpcError as error:
            self.close()
            if self._expired:
                raise errors.DeadlineExceeded(
                    self._name, grpc.StatusCode.DEADLINE_EXCEEDED,
                    f"no message within {limit:g} s") from None
            raise errors.from_rpc_error(self._name, error) from None
        finally:
            self._wait_until = None

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self._call.cancel()

    def __del__(self):
        self.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
