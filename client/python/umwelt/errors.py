"""Errors of calls to an Umwelt server, as exceptions.

Every failed call raises an `UmweltError` (or the subclass for its gRPC code)
that carries the gRPC status code (`code`, a `grpc.StatusCode`), the server's
sentence unchanged (`details`) and the call that failed (`call`):

    try:
        client.get_session("s-0000-nosuch")
    except umwelt.NotFound as error:
        print(error)          # GetSession failed: NOT_FOUND: no session ...
        error.code            # grpc.StatusCode.NOT_FOUND
        error.details         # the server's sentence

Bad arguments given to the library itself (a negative seed, an unknown body
kind) are Python's own ValueError and TypeError, naming the argument.
"""

from __future__ import annotations

import grpc

__all__ = [
    "UmweltError", "InvalidArgument", "NotFound", "Unauthenticated", "PermissionDenied",
    "FailedPrecondition", "ResourceExhausted", "Unavailable", "DeadlineExceeded",
    "Cancelled", "SessionEnded", "ServerExited", "from_rpc_error", "from_code",
]


class UmweltError(Exception):
    """A call to the server failed: `code` (grpc.StatusCode), `details` (the
    server's sentence, or ours when the failure is on this side) and `call`
    (the RPC, e.g. "Join"); `context` says what it was about when the call
    alone does not ("for tick 5 of agent-1 in s-0001-3fa9c2"). str() is
    "CALL [CONTEXT] failed: CODE: DETAILS"."""

    code = grpc.StatusCode.UNKNOWN

    def __init__(self, call: str, code: grpc.StatusCode, details: str, context: str = ""):
        what = f"{call} {context}" if context else call
        super().__init__(f"{what} failed: {code.name}: {details}")
        self.call = call
        self.code = code
        self.details = details
        self.context = context


class InvalidArgument(UmweltError):
    """INVALID_ARGUMENT: a malformed request or config; the field is named."""


class NotFound(UmweltError):
    """NOT_FOUND: an unknown (or reaped) session, agent or recording."""


class Unauthenticated(UmweltError):
    """UNAUTHENTICATED: a missing or wrong agent token, or a missing admin or
    watch token where one is needed."""


class PermissionDenied(UmweltError):
    """PERMISSION_DENIED: a wrong admin or watch token."""


class FailedPrecondition(UmweltError):
    """FAILED_PRECONDITION: the request does not fit the session's state."""


class ResourceExhausted(UmweltError):
    """RESOURCE_EXHAUSTED: a server or session limit, which is named."""


class Unavailable(UmweltError):
    """UNAVAILABLE: the server cannot be reached or is stopping."""


class DeadlineExceeded(UmweltError):
    """DEADLINE_EXCEEDED: no answer within the call's deadline (or the wait
    for one result)."""


class Cancelled(UmweltError):
    """CANCELLED: the call was cancelled (by this side)."""


class SessionEnded(FailedPrecondition):
    """An experiment was sent to a session that has ended (`status`:
    "TRUNCATED" or "CLOSED")."""

    def __init__(self, call: str, details: str, status: str, context: str = ""):
        super().__init__(call, grpc.StatusCode.FAILED_PRECONDITION, details, context)
        self.status = status


class ServerExited(Unavailable):
    """The embedded umwelt-server this process started has exited."""

    def __init__(self, call: str, details: str):
        super().__init__(call, grpc.StatusCode.UNAVAILABLE, details)


_BY_CODE = {
    grpc.StatusCode.INVALID_ARGUMENT: InvalidArgument,
    grpc.StatusCode.NOT_FOUND: NotFound,
    grpc.StatusCode.UNAUTHENTICATED: Unauthenticated,
    grpc.StatusCode.PERMISSION_DENIED: PermissionDenied,
    grpc.StatusCode.FAILED_PRECONDITION: FailedPrecondition,
    grpc.StatusCode.RESOURCE_EXHAUSTED: ResourceExhausted,
    grpc.StatusCode.UNAVAILABLE: Unavailable,
    grpc.StatusCode.DEADLINE_EXCEEDED: DeadlineExceeded,
    grpc.StatusCode.CANCELLED: Cancelled,
}
_BY_NUMBER = {code.value[0]: code for code in grpc.StatusCode}


def from_code(call: str, code, details: str, context: str = "") -> UmweltError:
    """The exception for `code`: a grpc.StatusCode or its number (as in
    ExperimentError.code)."""
    if not isinstance(code, grpc.StatusCode):
        code = _BY_NUMBER.get(int(code), grpc.StatusCode.UNKNOWN)
    return _BY_CODE.get(code, UmweltError)(call, code, details, context)


def from_rpc_error(call: str, error: grpc.RpcError) -> UmweltError:
    """The exception for a failed gRPC call, keeping its code and details."""
    code = error.code() if hasattr(error, "code") else None
    details = error.details() if hasattr(error, "details") else None
    return from_code(call, code or grpc.StatusCode.UNKNOWN, details or str(error))
