"""The protocol's code tables (``zenoh-bridge/PROTOCOL.md``), as the native client has them
(zenoh-bridge's ``wire_codes!`` tables): nothing here encodes or decodes, the native
``RemoteShards`` (zenoh-bridge's Rust client) does."""

from __future__ import annotations

from .._native import remote_codes

#: Protocol version spoken by this client.
PROTOCOL_VERSION: int
_types: list[tuple[str, int]]
_errors: list[tuple[int, str]]
PROTOCOL_VERSION, _types, _errors = remote_codes()

#: Message types by name (``open`` .. ``info``, ``error``); a reply has its request's | 0x80.
MSG_TYPES: dict[str, int] = dict(_types)
OPEN, RESET, STEP, SPEC, SNAPSHOT, RESTORE, CLOSE, INFO, ERROR = (
    MSG_TYPES[name] for name in
    ("open", "reset", "step", "spec", "snapshot", "restore", "close", "info", "error")
)
#: Error codes of error replies, by code.
ERROR_CODES: dict[int, str] = dict(_errors)
