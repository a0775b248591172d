"""Zenoh sessions and requests: one client session per endpoint (:class:`Link`), one remote
env session per server (:class:`Shard`), each request a Zenoh ``get`` answered by one reply
within the timeout, and the server's liveliness token watched so that a dead server is
reported as lost rather than as slow.
"""

from __future__ import annotations

import json
import os
import time
from typing import Any, Mapping

import zenoh

from . import _wire
from ._errors import NoServerError, RemoteError, RemoteTimeoutError, ServerLostError


def zenoh_config(endpoint: str, extra: Any) -> zenoh.Config:
    """Client-mode config connecting to ``endpoint`` only (multicast scouting off), on top of
    ``extra``: a JSON5 file path, or a dict of config keys (``"transport/auth/..."`` or
    nested objects), e.g. TLS or user/password settings."""
    if isinstance(extra, (str, os.PathLike)):
        cfg = zenoh.Config.from_file(os.fspath(extra))
    else:
        cfg = zenoh.Config()
    keys = dict(extra) if isinstance(extra, Mapping) else {}
    cfg.insert_json5("mode", json.dumps(keys.pop("mode", "client")))
    cfg.insert_json5("scouting/multicast/enabled", "false")
    for key, value in keys.items():
        cfg.insert_json5(key, json.dumps(value))
    cfg.insert_json5("connect/endpoints", json.dumps([endpoint]))
    return cfg


class Link:
    """One Zenoh session, to one endpoint."""

    def __init__(self, endpoint: str, extra_config: Any):
        self.endpoint = endpoint
        try:
            self.session = zenoh.open(zenoh_config(endpoint, extra_config))
        except zenoh.ZError as e:
            raise NoServerError(f"cannot connect to {endpoint}: {e}") from e

    def servers(self, prefix: str, timeout: float) -> list[str]:
        """Names of the servers whose liveliness tokens this link sees, sorted."""
        names = set()
        start = f"{prefix}/"
        for reply in self.session.liveliness().get(f"{prefix}/*/alive", timeout=timeout):
            if reply.ok is not None:
                key = str(reply.ok.key_expr)
                if key.startswith(start) and key.endswith("/alive"):
                    names.add(key[len(start):-len("/alive")])
        return sorted(names)

    def discover(self, prefix: str, timeout: float) -> list[str]:
        """:meth:`servers`, waiting (bounded) for the first liveliness tokens to arrive."""
        deadline = time.monotonic() + min(timeout, 5.0)
        while True:
            names = self.servers(prefix, min(timeout, 2.0))
            if names or time.monotonic() >= deadline:
                return names
            time.sleep(0.05)

    def close(self) -> None:
        try:
            self.session.close()
        except Exception:  # noqa: BLE001 - best effort at shutdown
            pass


#: A request on its way: the Zenoh reply handler, when it was sent, its key.
Pending = tuple[Any, float, str]


class Shard:
    """One session on one server: envs ``offset .. offset + num_envs`` of the vector."""

    def __init__(self, link: Link, prefix: str, server: str, num_envs: int, offset: int,
                 config: dict[str, Any], timeout: float):
        self.link, self.server, self.num_envs, self.offset = link, server, num_envs, offset
        self.timeout = timeout
        self.next_id = 1
        self.closed = False
        self._lost = False
        # A channel polled on demand (a callback would run a Python thread that blocks the
        # interpreter's exit before the sessions are closed).
        self._watch = link.session.liveliness().declare_subscriber(f"{prefix}/{server}/alive", history=True)
        key = f"{prefix}/{server}/open"
        message = _wire.encode(_wire.OPEN, 0, **_wire.open_parts(num_envs, offset, config))
        reply = _wire.json_body(_wire.decode(self._wait(self._send(key, message)), _wire.OPEN, 0, server))
        self.session_id: str = reply["session"]
        #: The spec reply of the session (PROTOCOL.md § spec).
        self.spec: dict[str, Any] = reply["spec"]
        self.base = f"{prefix}/{server}/{self.session_id}"

    def lost(self) -> bool:
        """Whether the server's liveliness token has disappeared (sticky)."""
        while not self._lost:
            try:
                sample = self._watch.try_recv()
            except zenoh.ZError:
                break
            if sample is None:
                break
            if sample.kind == zenoh.SampleKind.DELETE:
                self._lost = True
        return self._lost

    def _await_lost(self, seconds: float) -> bool:
        deadline = time.monotonic() + seconds
        while not self.lost() and time.monotonic() < deadline:
            time.sleep(0.01)
        return self.lost()

    def _lost_error(self) -> ServerLostError:
        return ServerLostError(
            f"server {self.server!r} (via {self.link.endpoint}) is lost: its liveliness token "
            f"disappeared, session {getattr(self, 'session_id', '?')} and its episodes are gone"
        )

    def _send(self, key: str, payload: bytes) -> Pending:
        if self.lost():
            raise self._lost_error()
        handler = self.link.session.get(
            key, payload=payload, timeout=self.timeout,
            consolidation=zenoh.ConsolidationMode.NONE,
        )
        return handler, time.monotonic(), key

    def _wait(self, pending: Pending) -> bytes:
        handler, start, key = pending
        try:
            reply = handler.recv()
        except zenoh.ZError:
            reply = None  # the query ended without any reply
        if reply is not None:
            if reply.ok is not None:
                return reply.ok.payload.to_bytes()
            payload = reply.err.payload.to_bytes()
            if payload[:4] == _wire.MAGIC:  # the server's error reply to a wildcard key
                return payload
            if payload != b"Timeout":
                raise RemoteError(f"zenoh error reply on `{key}`: {payload[:200]!r}")
        # Zenoh's timeout, or nothing serves the key (a dead server's token removal may
        # arrive just after the query ends).
        if self._await_lost(min(0.5, max(0.0, self.timeout - (time.monotonic() - start)))):
            raise self._lost_error()
        if reply is not None or time.monotonic() - start >= self.timeout - 0.02:
            raise RemoteTimeoutError(
                f"no reply from server {self.server!r} on `{key}` within {self.timeout} s "
                "(the same request may be sent again: the server executes it at most once)"
            )
        raise NoServerError(
            f"no server answered on `{key}` via {self.link.endpoint} (server down, "
            "wrong prefix, or access denied)"
        )

    def begin(self, op: int, **parts: Any) -> tuple[int, Pending]:
        """Sends request ``op`` (id ``next_id``; ``parts`` from ``_wire``) without waiting."""
        if self.closed:
            raise RemoteError("the remote environment is closed")
        return op, self._send(f"{self.base}/{_wire.OPS[op]}", _wire.encode(op, self.next_id, **parts))

    def finish(self, pending: tuple[int, Pending]) -> _wire.Reply:
        """The reply of :meth:`begin`. A failed request keeps its id: sent again, the server
        executes it at most once (PROTOCOL.md § Ordering)."""
        op, p = pending
        reply = _wire.decode(self._wait(p), op, self.next_id, self.server)
        self.next_id += 1
        return reply

    def call(self, op: int, **parts: Any) -> _wire.Reply:
        return self.finish(self.begin(op, **parts))

    def close(self) -> None:
        if self.closed:
            return
        try:
            if not self.lost():
                self.timeout = min(self.timeout, 1.0)
                self.call(_wire.CLOSE)
        except (RemoteError, zenoh.ZError):
            pass
        self.closed = True
        try:
            self._watch.undeclare()
        except Exception:  # noqa: BLE001
            pass
