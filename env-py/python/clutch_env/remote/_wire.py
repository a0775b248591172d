"""The wire format of ``zenoh-bridge/PROTOCOL.md`` (version 2): every message a 32-byte
header, a binary section of raw little-endian arrays and a JSON section; ``struct`` and
``numpy`` only. Requests are built here and replies parsed here, nothing is sent.
"""

from __future__ import annotations

import json
import struct
from typing import Any, NamedTuple, Sequence

import numpy as np

from .._spec import SignalRow
from ._errors import RemoteError, server_error

#: Protocol version spoken by this client.
PROTOCOL_VERSION = 2

HEADER = struct.Struct("<4sHBBQIIII")
MAGIC = b"CLZB"

# Message types (PROTOCOL.md § Messages); a reply has the request's type | 0x80.
OPEN, RESET, STEP, SPEC, SNAPSHOT, RESTORE, CLOSE, INFO = range(1, 9)
ERROR = 0xFF
#: The key operation of each request type (the last chunk of its key).
OPS = {OPEN: "open", RESET: "reset", STEP: "step", SPEC: "spec", SNAPSHOT: "snapshot",
       RESTORE: "restore", CLOSE: "close", INFO: "info"}
# Flags.
RESET_HAS_MASK = 0x01
STEP_HAS_FINAL_OBS = 0x01
STEP_HAS_RESIDUAL = 0x02
STEP_HAS_RESET_IN_STEP = 0x04


class Reply(NamedTuple):
    """A decoded reply: header fields and the two sections."""

    flags: int
    n: int
    d: int
    binary: memoryview
    body: bytes


def encode(msg_type: int, request_id: int, *, flags: int = 0, n: int = 0, d: int = 0,
           binary: bytes = b"", body: bytes = b"") -> bytes:
    """One message."""
    header = HEADER.pack(MAGIC, PROTOCOL_VERSION, msg_type, flags, request_id, n, d,
                         len(binary), len(body))
    return header + binary + body


def decode(buf: bytes, expected: int, request_id: int, server: str) -> Reply:
    """The reply to request ``expected`` number ``request_id``; an error reply raises its
    ``ServerError``, anything else that is not that reply a ``RemoteError``."""
    if len(buf) < HEADER.size:
        raise RemoteError(f"server {server!r}: reply of {len(buf)} bytes is shorter than a header")
    magic, version, mtype, flags, rid, n, d, bin_len, json_len = HEADER.unpack_from(buf)
    if magic != MAGIC or version != PROTOCOL_VERSION:
        raise RemoteError(f"server {server!r}: not a protocol-{PROTOCOL_VERSION} reply")
    if len(buf) != HEADER.size + bin_len + json_len:
        raise RemoteError(f"server {server!r}: reply lengths disagree with its header")
    body = buf[HEADER.size + bin_len:]
    if mtype == ERROR:
        e = json.loads(body)
        raise server_error(int(e["code"]), str(e["message"]), server)
    if mtype != (expected | 0x80):
        raise RemoteError(f"server {server!r}: reply type 0x{mtype:02x} to a 0x{expected:02x} request")
    if rid != request_id:
        raise RemoteError(f"server {server!r}: reply to request {rid}, expected {request_id}")
    return Reply(flags, n, d, memoryview(buf)[HEADER.size:HEADER.size + bin_len], body)


# -- requests ----------------------------------------------------------------------------
def open_parts(num_envs: int, stream_offset: int, config: dict[str, Any],
               client: str | None = None) -> dict[str, Any]:
    """An open request of ``num_envs`` envs with the streams of envs ``stream_offset ..``
    (``client``: this client's Zenoh id, the server's per-client quota key)."""
    body: dict[str, Any] = {"num_envs": num_envs, "seed": 0, "stream_offset": stream_offset,
                            "config": config}
    if client is not None:
        body["client"] = client
    return {"body": json.dumps(body).encode()}


def reset_parts(seeds: Sequence[int | None], mask: np.ndarray | None,
                stream_offset: int) -> dict[str, Any]:
    """A reset request: env ``i`` selected by ``mask`` (all without) and reseeded from the
    stream ``(seeds[i], stream_offset + i)`` where ``seeds[i]`` is not ``None``."""
    body: dict[str, Any] = {"stream_offset": stream_offset}
    if all(s == seeds[0] for s in seeds):
        if seeds[0] is not None:
            body["seed"] = seeds[0]
    else:
        body["seeds"] = list(seeds)
    parts: dict[str, Any] = {"body": json.dumps(body).encode()}
    if mask is not None:
        parts.update(flags=RESET_HAS_MASK, n=len(mask), binary=mask.astype(np.uint8).tobytes())
    return parts


def step_parts(actions: np.ndarray) -> dict[str, Any]:
    """A step request with the ``(n, action_dim)`` actions of ``n`` envs (header ``d`` =
    action entries per env)."""
    n, dim = actions.shape
    return {"n": n, "d": dim, "binary": np.ascontiguousarray(actions, dtype="<f4").tobytes()}


# -- replies -----------------------------------------------------------------------------
def observations(reply: Reply) -> np.ndarray:
    """The ``(n, d)`` observations of a reset or restore reply (a view of the reply)."""
    return np.frombuffer(reply.binary, dtype="<f4").reshape(reply.n, reply.d)


def json_body(reply: Reply) -> Any:
    return json.loads(reply.body)


def parse_step(reply: Reply) -> dict[str, Any]:
    """The arrays of a step reply (PROTOCOL.md § Step reply), views of the reply."""
    flags, n, d = reply.flags, reply.n, reply.d
    at = 0

    def take(dtype: str, count: int) -> np.ndarray:
        nonlocal at
        a = np.frombuffer(reply.binary, dtype=dtype, count=count, offset=at)
        at += a.nbytes
        return a

    out: dict[str, Any] = {"rewards": take("<f8", n), "jerk": take("<f8", n)}
    if flags & STEP_HAS_RESIDUAL:
        out["base_current"] = take("<f8", n)
        out["clamp_load_ref"] = take("<f8", n)
    out["obs"] = take("<f4", n * d).reshape(n, d)
    if flags & STEP_HAS_FINAL_OBS:
        out["final_obs"] = take("<f4", n * d).reshape(n, d)
    out["terminated"] = take("u1", n).astype(np.bool_)
    out["truncated"] = take("u1", n).astype(np.bool_)
    # Sent only when some env was reset in the step: without the flag, none was.
    if flags & STEP_HAS_RESET_IN_STEP:
        out["reset_in_step"] = take("u1", n).astype(np.bool_)
    else:
        out["reset_in_step"] = np.zeros(n, dtype=np.bool_)
    out["episodes"] = json.loads(reply.body)["episodes"] if reply.body else []
    return out


def signal_rows(space: dict[str, Any]) -> list[SignalRow]:
    """The ``(name, unit, scale, low, high)`` rows of a spec's observation or action."""
    return [(s["name"], s["unit"], float(s["scale"]), float(s["low"]), float(s["high"]))
            for s in space["signals"]]
