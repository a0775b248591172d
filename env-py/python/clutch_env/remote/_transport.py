"""Zenoh sessions and requests: one client session per endpoint (:class:`Link`), one remote
env session per server (:class:`Shard`), each request a Zenoh ``get`` answered by one reply
within the timeout, and the server's liveliness token watched so that a dead server is
reported as lost rather than as slow.

Trust (PROTOCOL.md § Authentication): session requests carry the HMAC-SHA256 tag of the
session token the open reply gave, and only replies tagged with it (or untagged error replies
from the Zenoh id that answered the open) are accepted; open and info replies only from a
trusted replier (a node the link is directly connected to, or any node when the link reaches
routers only). A request gets a fresh id, but for a byte-identical retry of a request that
timed out, which reuses its id.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import os
import time
from typing import Any, Mapping

import zenoh

from . import _wire
from ._errors import (
    NoServerError, OversizedRequestError, RemoteError, RemoteTimeoutError, ServerLostError,
)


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

    def trusted(self, reply: Any) -> bool:
        """Whether ``reply`` (to a server request) comes from a node this link trusts: one it
        is directly connected to (the server peer of the default deployment), or any node
        when the link reaches routers only."""
        info = self.session.info
        peers = {str(z) for z in info.peers_zid()}
        direct = peers | {str(z) for z in info.routers_zid()} | {str(info.zid())}
        return replier_zid(reply) in direct or not peers

    def servers(self, prefix: str, timeout: float) -> list[str]:
        """Names of the servers whose liveliness tokens this link sees and that a trusted
        replier answers for (a token planted by someone else names no server), sorted."""
        names = set()
        start = f"{prefix}/"
        for reply in self.session.liveliness().get(f"{prefix}/*/alive", timeout=timeout):
            if reply.ok is not None:
                key = str(reply.ok.key_expr)
                if key.startswith(start) and key.endswith("/alive"):
                    names.add(key[len(start):-len("/alive")])
        probes = [(name, self.session.get(f"{prefix}/{name}/info",
                                          payload=_wire.encode(_wire.INFO, 0), timeout=timeout,
                                          consolidation=zenoh.ConsolidationMode.NONE))
                  for name in sorted(names)]
        verified = []
        for name, handler in probes:
            for reply in handler:
                if reply.ok is not None and self.trusted(reply):
                    verified.append(name)
                    break
        return verified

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


#: This process's client id in open requests: the key of the server's per-client session
#: quota (one per process, whatever the number of envs and links it opens).
CLIENT_ID = os.urandom(8).hex()


def replier_zid(reply: Any) -> str | None:
    """The Zenoh id of the node that sent ``reply``, as text."""
    rid = getattr(reply, "replier_id", None)
    if rid is None:
        return None
    return str(getattr(rid, "zid", rid))


def _tag(token: bytes, domain: bytes, key: str, payload: bytes) -> bytes:
    return hmac.new(token, domain + key.encode() + b"\0" + payload, hashlib.sha256).digest()


#: A request on its way: the Zenoh reply handler, when it was sent, its key.
Pending = tuple[Any, float, str]


class Shard:
    """One session on one server: envs ``offset .. offset + num_envs`` of the vector."""

    def __init__(self, link: Link, prefix: str, server: str, num_envs: int, offset: int,
                 config: dict[str, Any], timeout: float):
        self.link, self.server, self.num_envs, self.offset = link, server, num_envs, offset
        self.timeout = timeout
        self.prefix = prefix
        self.next_id = 1
        #: The last request that got no reply: (type, id, bytes); only a byte-identical
        #: request reuses its id.
        self.unanswered: tuple[int, int, bytes] | None = None
        self.closed = False
        self._lost = False
        self._token: bytes | None = None
        self._server_zid: str | None = None
        self._presence: Any = None
        # A channel polled on demand (a callback would run a Python thread that blocks the
        # interpreter's exit before the sessions are closed).
        self._watch = link.session.liveliness().declare_subscriber(f"{prefix}/{server}/alive", history=True)
        key = f"{prefix}/{server}/open"
        message = _wire.encode(_wire.OPEN, 0, **_wire.open_parts(
            num_envs, offset, config, client=CLIENT_ID))
        raw, self._server_zid = self._wait(self._send(key, message), link.trusted)
        reply = _wire.json_body(_wire.decode(raw, _wire.OPEN, 0, server))
        self.session_id: str = reply["session"]
        try:
            self._token = bytes.fromhex(reply["token"])
        except (KeyError, TypeError, ValueError) as e:
            raise RemoteError(f"server {server!r}: open reply without a valid token") from e
        #: The spec reply of the session (PROTOCOL.md § spec).
        self.spec: dict[str, Any] = reply["spec"]
        #: The server's request limit (None from a server that does not say): a larger
        #: request is refused here, since Zenoh drops it without any reply.
        self.max_request_bytes: int | None = reply.get("max_request_bytes")
        self.base = f"{prefix}/{server}/{self.session_id}"
        # This client's liveliness for the session: if the process dies, the server closes it.
        self._presence = link.session.liveliness().declare_token(f"{self.base}/client")

    def lost(self) -> bool:
        """Whether the server's liveliness token has disappeared (sticky): some token on its
        key was removed and a liveliness query finds none left (a token planted and withdrawn
        by another node does not make a live server lost)."""
        removed = False
        while not self._lost:
            try:
                sample = self._watch.try_recv()
            except zenoh.ZError:
                break
            if sample is None:
                break
            if sample.kind == zenoh.SampleKind.DELETE:
                removed = True
        if removed and not self._lost:
            alive = any(r.ok is not None for r in self.link.session.liveliness().get(
                f"{self.prefix}/{self.server}/alive", timeout=0.5))
            self._lost = not alive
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
        extra = {}
        if self._token is not None:
            extra["attachment"] = _tag(self._token, b"Q", key, payload)
        handler = self.link.session.get(
            key, payload=payload, timeout=self.timeout,
            consolidation=zenoh.ConsolidationMode.NONE, **extra,
        )
        return handler, time.monotonic(), key

    def _accepts(self, key: str, reply: Any) -> bool:
        """Whether this session accepts ``reply``: tagged with its token, or an untagged
        error reply from the Zenoh id that answered the open."""
        from_server = self._server_zid is not None and replier_zid(reply) == self._server_zid
        if reply.ok is not None:
            payload = reply.ok.payload.to_bytes()
            att = reply.ok.attachment
            if att is not None and self._token is not None and hmac.compare_digest(
                    att.to_bytes(), _tag(self._token, b"R", key, payload)):
                return True
            return from_server and len(payload) > 6 and payload[6] == _wire.ERROR
        return from_server or reply.err.payload.to_bytes() == b"Timeout"

    def _wait(self, pending: Pending, accept: Any = None) -> tuple[bytes, str | None]:
        """The payload of the first accepted reply and its replier's Zenoh id."""
        handler, start, key = pending
        accept = accept or (lambda r: self._accepts(key, r))
        reply, ignored = None, False
        while True:
            try:
                reply = handler.recv()
            except zenoh.ZError:
                reply = None  # the query ended without any (more) reply
                break
            if accept(reply):
                break
            ignored = True
        if reply is not None:
            if reply.ok is not None:
                return reply.ok.payload.to_bytes(), replier_zid(reply)
            payload = reply.err.payload.to_bytes()
            if payload[:4] == _wire.MAGIC:  # the server's error reply to a wildcard key
                return payload, replier_zid(reply)
            if payload != b"Timeout":
                raise RemoteError(f"zenoh error reply on `{key}`: {payload[:200]!r}")
        # Zenoh's timeout, or nothing serves the key (a dead server's token removal may
        # arrive just after the query ends).
        if self._await_lost(min(0.5, max(0.0, self.timeout - (time.monotonic() - start)))):
            raise self._lost_error()
        if reply is not None or ignored or time.monotonic() - start >= self.timeout - 0.02:
            raise RemoteTimeoutError(
                f"no reply from server {self.server!r} on `{key}` within {self.timeout} s "
                "(the same request may be sent again: the server executes it at most once)"
            )
        raise NoServerError(
            f"no server answered on `{key}` via {self.link.endpoint} (server down, "
            "wrong prefix, or access denied)"
        )

    def begin(self, op: int, **parts: Any) -> tuple[int, int, bytes, Pending]:
        """Sends request ``op`` (``parts`` from ``_wire``) without waiting: with the id of
        the request that timed out if it is byte-identical to it (a retry), else a new id."""
        if self.closed:
            raise RemoteError("the remote environment is closed")
        message = None
        if self.unanswered is not None and self.unanswered[0] == op:
            candidate = _wire.encode(op, self.unanswered[1], **parts)
            if candidate == self.unanswered[2]:
                rid, message = self.unanswered[1], candidate
        if message is None:
            rid = self.next_id
            self.next_id += 1
            message = _wire.encode(op, rid, **parts)
        if self.max_request_bytes is not None and len(message) > self.max_request_bytes:
            # Not sent; its id stays unused (ids may have gaps).
            raise OversizedRequestError(
                f"{_wire.OPS[op]} request of {len(message)} bytes exceeds the limit of server "
                f"{self.server!r} ({self.max_request_bytes} bytes, --max-request-bytes): not sent"
            )
        return op, rid, message, self._send(f"{self.base}/{_wire.OPS[op]}", message)

    def finish(self, pending: tuple[int, int, bytes, Pending]) -> _wire.Reply:
        """The reply of :meth:`begin`. A request without reply can be retried: the same
        request again reuses its id, and the server executes it at most once (PROTOCOL.md
        § Ordering)."""
        op, rid, message, p = pending
        try:
            raw, _ = self._wait(p)
        except (RemoteTimeoutError, NoServerError):
            self.unanswered = (op, rid, message)
            raise
        self.unanswered = None
        return _wire.decode(raw, op, rid, self.server)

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
        for handle in (self._presence, self._watch):
            try:
                if handle is not None:
                    handle.undeclare()
            except Exception:  # noqa: BLE001
                pass
        self._presence = None
