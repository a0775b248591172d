"""The errors of the remote environments and the protocol's error codes
(``zenoh-bridge/PROTOCOL.md`` § Errors). Every one is a ``clutch_env.ClutchEnvError``."""

from __future__ import annotations

from .._native import ClutchEnvError
from ._wire import ERROR_CODES

#: The code of an environment's refusal (a bad option, action, mask, seed or snapshot).
INVALID_ARGUMENT = next(code for code, name in ERROR_CODES.items() if name == "invalid_argument")


class RemoteError(ClutchEnvError):
    """A remote environment failed (base of the errors of ``clutch_env.remote``)."""


class ServerError(RemoteError):
    """The server answered with an error reply: ``code`` (int), ``name``, ``message``."""

    def __init__(self, code: int, message: str, server: str = "?"):
        self.code = code
        self.name = ERROR_CODES.get(code, "unknown")
        self.message = message
        self.server = server
        super().__init__(f"server {server!r}: {self.name} ({code}): {message}")


class InvalidRemoteArgumentError(ServerError, ValueError):
    """The environment rejected an option, an action or a snapshot (``invalid_argument``)."""


class OversizedRequestError(RemoteError, ValueError):
    """A request larger than the server's ``--max-request-bytes``: refused by the client
    before sending (Zenoh would drop it without a reply). ``code`` and ``name`` are those of
    the server's ``oversized`` error."""

    code = next(code for code, name in ERROR_CODES.items() if name == "oversized")
    name = "oversized"


class RemoteTimeoutError(RemoteError, TimeoutError):
    """No reply within the timeout."""


class ServerLostError(RemoteError, ConnectionError):
    """The server's liveliness token disappeared: its sessions are gone."""


class NoServerError(RemoteError, ConnectionError):
    """No server reachable (endpoint down, wrong prefix, or access denied)."""


class UntrustedEndpointError(RemoteError, ConnectionError):
    """A ``unixsock-stream/`` endpoint whose directory is not private to this user (owned by
    another user, or open to group or others): not connected to, since whoever listens there
    may not be the server (SECURITY.md § Deployments)."""


def server_error(code: int, message: str, server: str) -> ServerError:
    """The error of an error reply."""
    cls = InvalidRemoteArgumentError if code == INVALID_ARGUMENT else ServerError
    return cls(code, message, server)
