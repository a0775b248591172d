"""Remote stepping over Zenoh: environments hosted by ``clutch-zenoh-server`` processes.

- :class:`RemoteVectorEnv`: a ``gymnasium.vector.VectorEnv``, the remote twin of
  :class:`clutch_env.ClutchVectorEnv` (same options, same spaces, same infos; with the same
  seeds, bit-identical trajectories);
- :class:`RemoteVecEnv`: a stable-baselines3 ``VecEnv``, the twin of
  :class:`clutch_env.sb3.ClutchVecEnv`.

Both take ``endpoints`` (Zenoh locators such as ``"tcp/127.0.0.1:7447"``): the client opens one
Zenoh session in client mode per endpoint, finds the servers behind it through their
liveliness tokens (``<prefix>/<server>/alive``) and shards the ``num_envs`` envs over all of
them (or over ``servers=[...]``), envs ``a_k .. a_k + m_k`` on shard ``k`` with the random
streams those envs have in one local vector, so that sharding changes nothing but speed. A
step sends every shard's request before it waits for any reply: the shards step in parallel.

Errors: the server's error replies raise :class:`ServerError` (``InvalidRemoteArgumentError``,
a ``ValueError``, for bad options or actions), a missing reply :class:`RemoteTimeoutError`
(a ``TimeoutError``) after ``timeout`` seconds, a server whose liveliness token disappears
:class:`ServerLostError` (a ``ConnectionError``) on the pending or next request, and an
endpoint without a server :class:`NoServerError`. Sessions are closed by ``close()``, when the
env is garbage-collected and at interpreter exit.

The wire protocol is ``zenoh-bridge/PROTOCOL.md``: a 32-byte header and raw little-endian
arrays, implemented here with ``struct`` and ``numpy`` only.
"""

from __future__ import annotations

import json
import os
import struct
import time
import weakref
from typing import Any, Mapping, Sequence

import gymnasium as gym
import numpy as np
import zenoh
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import ClutchEnvError, _infos, _options
from .vector import AUTORESET_OPTIONS, parse_autoreset_mode

__all__ = [
    "PROTOCOL_VERSION",
    "InvalidRemoteArgumentError",
    "NoServerError",
    "RemoteError",
    "RemoteTimeoutError",
    "RemoteVecEnv",
    "RemoteVectorEnv",
    "ServerError",
    "ServerLostError",
    "shard_sizes",
]

#: Protocol version spoken by this client.
PROTOCOL_VERSION = 1

_HEADER = struct.Struct("<4sHBBQIIII")
_MAGIC = b"CLZB"

# Message types (PROTOCOL.md § Messages).
OPEN, RESET, STEP, SPEC, SNAPSHOT, RESTORE, CLOSE, INFO = range(1, 9)
ERROR = 0xFF
_OPS = {OPEN: "open", RESET: "reset", STEP: "step", SPEC: "spec", SNAPSHOT: "snapshot",
        RESTORE: "restore", CLOSE: "close", INFO: "info"}
# Flags.
_RESET_HAS_MASK = 0x01
_STEP_HAS_FINAL_OBS = 0x01
_STEP_HAS_RESIDUAL = 0x02

#: Error codes of error replies (PROTOCOL.md § Errors).
ERROR_CODES = {
    1: "malformed", 2: "truncated", 3: "oversized", 4: "unknown_type",
    5: "unsupported_version", 6: "unknown_session", 7: "out_of_order",
    8: "invalid_argument", 9: "limit_exceeded", 10: "busy", 11: "internal",
}
_INVALID_ARGUMENT = 8
_UNKNOWN_SESSION = 6

# -- errors ------------------------------------------------------------------------------
class RemoteError(ClutchEnvError):
    """A remote environment failed (base of the errors of this module)."""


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


class RemoteTimeoutError(RemoteError, TimeoutError):
    """No reply within the timeout."""


class ServerLostError(RemoteError, ConnectionError):
    """The server's liveliness token disappeared: its sessions are gone."""


class NoServerError(RemoteError, ConnectionError):
    """No server reachable (endpoint down, wrong prefix, or access denied)."""


def _server_error(code: int, message: str, server: str) -> ServerError:
    cls = InvalidRemoteArgumentError if code == _INVALID_ARGUMENT else ServerError
    return cls(code, message, server)


# -- encoding ----------------------------------------------------------------------------
def _encode(msg_type: int, request_id: int, *, flags: int = 0, n: int = 0, d: int = 0,
            binary: bytes = b"", body: bytes = b"") -> bytes:
    header = _HEADER.pack(_MAGIC, PROTOCOL_VERSION, msg_type, flags, request_id, n, d,
                          len(binary), len(body))
    return header + binary + body


def _decode(buf: bytes, expected: int, request_id: int, server: str) -> tuple[tuple, memoryview, bytes]:
    """Header fields, binary section and JSON section of a reply; raises on an error reply."""
    if len(buf) < _HEADER.size:
        raise RemoteError(f"server {server!r}: reply of {len(buf)} bytes is shorter than a header")
    h = _HEADER.unpack_from(buf)
    magic, version, mtype, _flags, rid, _n, _d, bin_len, json_len = h
    if magic != _MAGIC or version != PROTOCOL_VERSION:
        raise RemoteError(f"server {server!r}: not a protocol-{PROTOCOL_VERSION} reply")
    if len(buf) != _HEADER.size + bin_len + json_len:
        raise RemoteError(f"server {server!r}: reply lengths disagree with its header")
    body = buf[_HEADER.size + bin_len:]
    if mtype == ERROR:
        e = json.loads(body)
        raise _server_error(int(e["code"]), str(e["message"]), server)
    if mtype != (expected | 0x80):
        raise RemoteError(f"server {server!r}: reply type 0x{mtype:02x} to a 0x{expected:02x} request")
    if rid != request_id:
        raise RemoteError(f"server {server!r}: reply to request {rid}, expected {request_id}")
    return h, memoryview(buf)[_HEADER.size:_HEADER.size + bin_len], body


def _config(options: Mapping[str, Any], autoreset: str) -> dict[str, Any]:
    """The ``EnvConfig`` JSON of keyword options, as the local envs take them: ``params`` may
    be a dict or a ``.toml``/``.json`` file (read here), ``randomization`` a dict or
    ``"nominal"``. The server validates the rest and names every bad field."""
    config: dict[str, Any] = {}
    for name, value in options.items():
        if name == "autoreset":
            raise ValueError("autoreset: use autoreset_mode=AutoresetMode.... (RemoteVecEnv: always same step)")
        if name == "params" and isinstance(value, (str, os.PathLike)):
            path = os.fspath(value)
            if path.endswith(".toml"):
                import tomllib

                with open(path, "rb") as f:
                    value = tomllib.load(f)
            else:
                with open(path, encoding="utf-8") as f:
                    value = json.load(f)
        if name == "randomization" and isinstance(value, str):
            if value != "nominal":
                raise ValueError(f"option `randomization`: `{value}` is not a preset (use \"nominal\" or a dict)")
            from . import nominal_randomization

            value = nominal_randomization()
        if value is None and name in ("params", "randomization"):
            continue
        config[name] = _options.jsonable(value, name)
    config["autoreset"] = autoreset
    return config


def shard_sizes(num_envs: int, shards: int) -> list[int]:
    """Envs per shard: as equal as possible, the first shards larger (as the Rust client)."""
    return [num_envs // shards + (1 if k < num_envs % shards else 0) for k in range(shards)]


# -- transport ---------------------------------------------------------------------------
def _zenoh_config(endpoint: str, zenoh_config: Any) -> zenoh.Config:
    """Client-mode config connecting to ``endpoint`` only (multicast scouting off), on top of
    ``zenoh_config``: a JSON5 file path, or a dict of config keys (``"transport/auth/..."`` or
    nested objects), e.g. TLS or user/password settings."""
    if isinstance(zenoh_config, (str, os.PathLike)):
        cfg = zenoh.Config.from_file(os.fspath(zenoh_config))
    else:
        cfg = zenoh.Config()
    extra = dict(zenoh_config) if isinstance(zenoh_config, Mapping) else {}
    cfg.insert_json5("mode", json.dumps(extra.pop("mode", "client")))
    cfg.insert_json5("scouting/multicast/enabled", "false")
    for key, value in extra.items():
        cfg.insert_json5(key, json.dumps(value))
    cfg.insert_json5("connect/endpoints", json.dumps([endpoint]))
    return cfg


class _Link:
    """One Zenoh session, to one endpoint."""

    def __init__(self, endpoint: str, zenoh_config: Any):
        self.endpoint = endpoint
        try:
            self.session = zenoh.open(_zenoh_config(endpoint, zenoh_config))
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

    def close(self) -> None:
        try:
            self.session.close()
        except Exception:  # noqa: BLE001 - best effort at shutdown
            pass


class _Shard:
    """One session on one server: envs ``offset .. offset + num_envs`` of the vector."""

    def __init__(self, link: _Link, prefix: str, server: str, num_envs: int, offset: int,
                 config: dict[str, Any], timeout: float):
        self.link, self.server, self.num_envs, self.offset = link, server, num_envs, offset
        self.timeout = timeout
        self.next_id = 1
        self.closed = False
        self._lost = False
        # A channel polled on demand (a callback would run a Python thread that blocks the
        # interpreter's exit before the sessions are closed).
        self._watch = link.session.liveliness().declare_subscriber(f"{prefix}/{server}/alive", history=True)
        body = json.dumps({"num_envs": num_envs, "seed": 0, "stream_offset": offset,
                           "config": config}).encode()
        buf = self._wait(self._send(f"{prefix}/{server}/open", _encode(OPEN, 0, body=body)),
                         f"{prefix}/{server}/open")
        _, _, reply = _decode(buf, OPEN, 0, server)
        reply = json.loads(reply)
        self.session_id: str = reply["session"]
        self.spec: dict[str, Any] = reply["spec"]
        self.obs_dim: int = int(self.spec["obs_dim"])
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

    def _send(self, key: str, payload: bytes) -> tuple[Any, float, str]:
        if self.lost():
            raise self._lost_error()
        handler = self.link.session.get(
            key, payload=payload, timeout=self.timeout,
            consolidation=zenoh.ConsolidationMode.NONE,
        )
        return handler, time.monotonic(), key

    def _wait(self, pending: tuple[Any, float, str], key: str) -> bytes:
        handler, start, _ = pending
        try:
            reply = handler.recv()
        except zenoh.ZError:
            reply = None  # the query ended without any reply
        if reply is not None:
            if reply.ok is not None:
                return reply.ok.payload.to_bytes()
            payload = reply.err.payload.to_bytes()
            if payload[:4] == _MAGIC:  # the server's error reply to a wildcard key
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

    def begin(self, op: int, **parts: Any) -> tuple[int, tuple[Any, float, str]]:
        """Sends request ``op`` (id ``next_id``) without waiting."""
        if self.closed:
            raise RemoteError("the remote environment is closed")
        return op, self._send(f"{self.base}/{_OPS[op]}", _encode(op, self.next_id, **parts))

    def finish(self, pending: tuple[int, tuple[Any, float, str]]) -> tuple[tuple, memoryview, bytes]:
        """The reply of :meth:`begin`: header, binary and JSON sections."""
        op, p = pending
        out = _decode(self._wait(p, p[2]), op, self.next_id, self.server)
        self.next_id += 1
        return out

    def call(self, op: int, **parts: Any) -> tuple[tuple, memoryview, bytes]:
        return self.finish(self.begin(op, **parts))

    def close(self) -> None:
        if self.closed:
            return
        try:
            if not self.lost():
                self.timeout = min(self.timeout, 1.0)
                self.call(CLOSE)
        except (RemoteError, zenoh.ZError):
            pass
        self.closed = True
        try:
            self._watch.undeclare()
        except Exception:  # noqa: BLE001
            pass


def _close_all(shards: list[_Shard], links: list[_Link]) -> None:
    for s in shards:
        s.close()
    for link in links:
        link.close()


def _parse_step(h: tuple, binary: memoryview, body: bytes) -> dict[str, Any]:
    """The arrays of a step reply (PROTOCOL.md § Step reply)."""
    flags, n, d = h[3], h[5], h[6]
    at = 0

    def take(dtype: str, count: int) -> np.ndarray:
        nonlocal at
        a = np.frombuffer(binary, dtype=dtype, count=count, offset=at)
        at += a.nbytes
        return a

    out: dict[str, Any] = {"rewards": take("<f8", n), "jerk": take("<f8", n)}
    if flags & _STEP_HAS_RESIDUAL:
        out["base_current"] = take("<f8", n)
        out["clamp_load_ref"] = take("<f8", n)
    out["obs"] = take("<f4", n * d).reshape(n, d)
    if flags & _STEP_HAS_FINAL_OBS:
        out["final_obs"] = take("<f4", n * d).reshape(n, d)
    out["terminated"] = take("u1", n).astype(np.bool_)
    out["truncated"] = take("u1", n).astype(np.bool_)
    out["episodes"] = json.loads(body)["episodes"] if body else []
    return out


# -- the sharded remote batch ------------------------------------------------------------
class _RemoteBatch:
    """``num_envs`` envs sharded over the servers behind ``endpoints``."""

    def __init__(self, endpoints: str | Sequence[str], num_envs: int, config: dict[str, Any], *,
                 servers: Sequence[str] | None, prefix: str, timeout: float, zenoh_config: Any):
        if isinstance(endpoints, str):
            endpoints = [endpoints]
        if not endpoints:
            raise ValueError("endpoints: give at least one Zenoh endpoint, e.g. 'tcp/127.0.0.1:7447'")
        if isinstance(num_envs, (bool, np.bool_)) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs: {num_envs!r} must be an int >= 1")
        self.num_envs = int(num_envs)
        self.links: list[_Link] = []
        self.shards: list[_Shard] = []
        self._finalizer = weakref.finalize(self, _close_all, self.shards, self.links)
        try:
            found: list[tuple[_Link, str]] = []
            seen: set[str] = set()
            for ep in endpoints:
                link = _Link(ep, zenoh_config)
                self.links.append(link)
                names = self._discover(link, prefix, timeout)
                for name in names:
                    if name not in seen and (servers is None or name in servers):
                        seen.add(name)
                        found.append((link, name))
            if servers is not None:
                missing = [s for s in servers if s not in seen]
                if missing:
                    raise NoServerError(f"servers {missing} not found behind {list(endpoints)}")
                found.sort(key=lambda ls: list(servers).index(ls[1]))
            if not found:
                raise NoServerError(f"no clutch-zenoh-server (prefix {prefix!r}) behind {list(endpoints)}")
            offset = 0
            for (link, name), size in zip(found, shard_sizes(self.num_envs, len(found))):
                if size:
                    self.shards.append(_Shard(link, prefix, name, size, offset, config, timeout))
                offset += size
        except BaseException:
            self.close()
            raise
        self.spec = self.shards[0].spec
        self.obs_dim = self.shards[0].obs_dim

    @staticmethod
    def _discover(link: _Link, prefix: str, timeout: float) -> list[str]:
        """Servers behind ``link``, waiting (bounded) for the first liveliness tokens."""
        deadline = time.monotonic() + min(timeout, 5.0)
        while True:
            names = link.servers(prefix, min(timeout, 2.0))
            if names or time.monotonic() >= deadline:
                return names
            time.sleep(0.05)

    def _split(self, values: Any) -> list[Any]:
        out, at = [], 0
        for s in self.shards:
            out.append(values[at:at + s.num_envs])
            at += s.num_envs
        return out

    def reset(self, seeds: list[int | None], mask: np.ndarray | None) -> np.ndarray:
        """Resets (env ``i`` reseeded with ``seeds[i]`` if given), in parallel over shards."""
        pending = []
        masks = self._split(mask) if mask is not None else [None] * len(self.shards)
        for s, sd, m in zip(self.shards, self._split(seeds), masks):
            body: dict[str, Any] = {"stream_offset": s.offset}
            if all(x == sd[0] for x in sd):
                if sd[0] is not None:
                    body["seed"] = sd[0]
            else:
                body["seeds"] = list(sd)
            parts: dict[str, Any] = {"body": json.dumps(body).encode()}
            if m is not None:
                parts.update(flags=_RESET_HAS_MASK, n=s.num_envs, binary=m.astype(np.uint8).tobytes())
            pending.append(s.begin(RESET, **parts))
        obs = []
        for s, p in zip(self.shards, pending):
            h, binary, _ = s.finish(p)
            obs.append(np.frombuffer(binary, dtype="<f4").reshape(h[5], h[6]))
        return np.concatenate(obs).astype(np.float32, copy=True)

    def step(self, actions: np.ndarray) -> dict[str, Any]:
        """Steps every shard (all requests sent before any reply is awaited); the arrays of
        the whole vector, the infos in the layout of the native step (``_infos``)."""
        pending = [s.begin(STEP, n=s.num_envs, binary=a.astype("<f4").tobytes())
                   for s, a in zip(self.shards, self._split(actions))]
        parts = []
        summaries: dict[int, dict[str, Any]] = {}
        for s, p in zip(self.shards, pending):
            r = _parse_step(*s.finish(p))
            for e in r["episodes"]:
                summaries[s.offset + int(e["env"])] = e["summary"]
            parts.append(r)
        out: dict[str, Any] = {}
        for key in ("rewards", "jerk", "base_current", "clamp_load_ref", "obs", "terminated", "truncated"):
            if key in parts[0]:
                out[key] = np.concatenate([p[key] for p in parts])
        out["obs"] = out["obs"].astype(np.float32, copy=True)
        # The step infos in the layout of the native ``VecEnv.step`` (see ``_infos``).
        info = {k: out.pop(k) for k in _infos.STEP_KEYS if k in out}
        if summaries:
            info["final_obs"] = np.concatenate(
                [p.get("final_obs", np.zeros((len(p["rewards"]), self.obs_dim), np.float32)) for p in parts]
            )
            info["summary"] = _infos.summary_arrays(summaries, self.num_envs)
        out["info"] = info
        return out

    def snapshot(self) -> list[str]:
        """The state of every shard (JSON texts)."""
        return [bytes(s.call(SNAPSHOT)[2]).decode() for s in self.shards]

    def restore(self, snapshots: Sequence[str]) -> np.ndarray:
        if len(snapshots) != len(self.shards):
            raise ValueError(f"{len(snapshots)} snapshots for {len(self.shards)} shards")
        obs = []
        for s, text in zip(self.shards, snapshots):
            h, binary, _ = s.call(RESTORE, body=text.encode())
            obs.append(np.frombuffer(binary, dtype="<f4").reshape(h[5], h[6]))
        return np.concatenate(obs).astype(np.float32, copy=True)

    def close(self) -> None:
        self._finalizer()


def _spaces(spec: Mapping[str, Any]) -> tuple[spaces.Box, spaces.Box]:
    o, a = spec["observation"], spec["action"]
    obs = spaces.Box(low=np.array(o["low"], dtype=np.float32), high=np.array(o["high"], dtype=np.float32),
                     dtype=np.float32)
    act = spaces.Box(low=float(a["low"]), high=float(a["high"]), shape=tuple(a["shape"]), dtype=np.float32)
    return obs, act


class RemoteVectorEnv(VectorEnv):
    """``num_envs`` engagement environments hosted by ``clutch-zenoh-server`` processes.

    ``RemoteVectorEnv(endpoints=["tcp/127.0.0.1:7447"], num_envs=N, **options)`` takes the
    options of :class:`clutch_env.ClutchVectorEnv` (``autoreset_mode`` included) and behaves
    as it does: same spaces, infos, autoreset and seeding (``reset(seed=s)``: env ``i`` from
    the stream ``(s, i)``; ``reset(seed=[...])``: one seed per env), so that with the same
    seeds the trajectories are bit-identical, however the envs are sharded.

    Arguments beside the options: ``endpoints`` (one Zenoh locator or a list; one client
    session each), ``servers`` (names to use, in order; default every server found),
    ``prefix`` (``"clutch"``), ``timeout`` (seconds per request, default 10), ``zenoh_config``
    (a JSON5 file or a dict of Zenoh config keys for TLS, user/password, ...; the client
    always runs in client mode on ``endpoints`` unless the dict sets ``mode``).

    Extra methods: :meth:`snapshot` / :meth:`restore` (the remote state, e.g. to branch
    episodes), :attr:`server_names`, :attr:`session_ids`.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, endpoints: str | Sequence[str], num_envs: int = 1, *,
                 autoreset_mode: Any = AutoresetMode.NEXT_STEP, servers: Sequence[str] | None = None,
                 prefix: str = "clutch", timeout: float = 10.0, zenoh_config: Any = None,
                 **options: Any):
        mode = parse_autoreset_mode(autoreset_mode)
        config = _config(options, AUTORESET_OPTIONS[mode])
        self._batch = _RemoteBatch(endpoints, num_envs, config, servers=servers, prefix=prefix,
                                   timeout=timeout, zenoh_config=zenoh_config)
        self.num_envs = self._batch.num_envs
        #: The resolved options (every field, defaults included), as the server has them.
        self.config: dict[str, Any] = self._batch.spec["config"]
        #: Names of the observation entries.
        self.observation_names = tuple(s["name"] for s in self._batch.spec["observation"]["signals"])
        self.single_observation_space, self.single_action_space = _spaces(self._batch.spec)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.render_mode = None
        self._mode = mode
        self._autoreset = np.zeros(self.num_envs, dtype=np.bool_)
        self._needs_reset = True
        self._seeded = False

    @property
    def server_names(self) -> list[str]:
        """The server of each shard."""
        return [s.server for s in self._batch.shards]

    @property
    def session_ids(self) -> list[str]:
        """The session id of each shard."""
        return [s.session_id for s in self._batch.shards]

    def reset(self, *, seed: int | Sequence[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets all envs, or those of ``options["reset_mask"]`` (a bool array)."""
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if options:
            raise ValueError(f"options: unknown reset options {sorted(options)}")
        if mask is not None:
            mask = np.asarray(mask)
            if mask.dtype != np.bool_ or mask.shape != (self.num_envs,):
                raise ValueError(f"reset_mask: a bool array of shape ({self.num_envs},), got {mask.dtype} {mask.shape}")
            if not mask.any():
                raise ValueError("reset_mask: selects no env")
        if isinstance(seed, (list, tuple, np.ndarray)):
            if len(seed) != self.num_envs:
                raise ValueError(f"seed: has {len(seed)} entries for {self.num_envs} envs")
            seeds = [_options.check_seed(s, f"seed[{i}]") for i, s in enumerate(seed)]
            self._seeded = self._seeded or all(s is not None for s in seeds)
        else:
            seed = _options.check_seed(seed)
            super().reset(seed=seed)
            if seed is None and not self._seeded:
                seed = int(self.np_random.integers(2**63))
            seeds = [seed] * self.num_envs
            self._seeded = True
        obs = self._batch.reset(seeds, mask)
        if mask is None:
            self._autoreset[:] = False
        else:
            self._autoreset[mask] = False
        self._needs_reset = False
        return obs, {}

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every env with its action (shape ``(num_envs, 1)``), all shards in parallel."""
        if self._needs_reset:
            raise gym.error.ResetNeeded("call reset() before step()")
        r = self._batch.step(_options.actions_array(actions, self.num_envs, single=False))
        terminated, truncated = r["terminated"], r["truncated"]
        done = terminated | truncated
        next_step = self._mode == AutoresetMode.NEXT_STEP
        stepped, self._autoreset = _infos.stepped_envs(next_step, self._autoreset, done)
        same_step = self._mode == AutoresetMode.SAME_STEP
        infos = _infos.vector_infos(r["info"], stepped, done, same_step)
        return r["obs"], r["rewards"], terminated, truncated, infos

    def snapshot(self) -> list[str]:
        """The complete remote state (one JSON text per shard), for :meth:`restore`."""
        return self._batch.snapshot()

    def restore(self, snapshot: Sequence[str]) -> np.ndarray:
        """Puts the envs back to a :meth:`snapshot` of this env (or of one with the same options
        and sharding); returns the observations there."""
        obs = self._batch.restore(snapshot)
        self._needs_reset = False
        return obs

    def close_extras(self, **kwargs: Any) -> None:
        """Closes the remote sessions and the Zenoh sessions."""
        self._batch.close()


# -- stable-baselines3 ----------------------------------------------------------------------
try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv as _SB3VecEnv
except ImportError:  # pragma: no cover - SB3 is optional
    _SB3VecEnv = None

if _SB3VecEnv is not None:

    class RemoteVecEnv(_SB3VecEnv):
        """The remote twin of :class:`clutch_env.sb3.ClutchVecEnv` for SB3 algorithms.

        ``RemoteVecEnv(endpoints, num_envs, seed=None, **options)`` with the arguments of
        :class:`RemoteVectorEnv` (episodes reset in the step that ends them, SB3's rule). Infos
        as ``ClutchVecEnv``'s: for an ended env ``terminal_observation``,
        ``TimeLimit.truncated``, ``episode`` = ``{"r", "l", "t"}`` and the episode summary;
        ``seed(s)`` gives env ``i`` the seed ``s + i`` at the next reset.
        """

        _FIXED = ("render_mode", "observation_space", "action_space", "metadata", "config",
                  "observation_names", "spec")

        def __init__(self, endpoints: str | Sequence[str], num_envs: int = 1, *,
                     seed: int | None = None, servers: Sequence[str] | None = None,
                     prefix: str = "clutch", timeout: float = 10.0, zenoh_config: Any = None,
                     **options: Any):
            config = _config(options, "same_step")
            self._batch = _RemoteBatch(endpoints, num_envs, config, servers=servers, prefix=prefix,
                                       timeout=timeout, zenoh_config=zenoh_config)
            self.config: dict[str, Any] = self._batch.spec["config"]
            self.observation_names = tuple(s["name"] for s in self._batch.spec["observation"]["signals"])
            self.render_mode = None
            self.spec = None
            self._env_attrs: list[dict[str, Any]] = [{} for _ in range(self._batch.num_envs)]
            self._actions: np.ndarray | None = None
            self._seeded = False
            self._t0 = time.time()
            obs_space, act_space = _spaces(self._batch.spec)
            super().__init__(self._batch.num_envs, obs_space, act_space)
            self.metadata = {"render_modes": []}
            if seed is not None:
                self.seed(_options.check_seed(seed))

        @property
        def server_names(self) -> list[str]:
            """The server of each shard."""
            return [s.server for s in self._batch.shards]

        def reset(self):
            """Resets every env (with the seeds of ``seed()``, if any); the observations."""
            for i, opts in enumerate(self._options):
                if opts:
                    raise ValueError(f"options: env {i}: unknown reset options {sorted(opts)}")
            seeds = [_options.check_seed(s, f"seed[{i}]") for i, s in enumerate(self._seeds)]
            if all(s is None for s in seeds) and not self._seeded:
                self.seed()
                seeds = list(self._seeds)
            obs = self._batch.reset(seeds, None)
            self._seeded = True
            self._reset_seeds()
            self._reset_options()
            self.reset_infos = [{} for _ in range(self.num_envs)]
            return obs

        def step_async(self, actions: np.ndarray) -> None:
            self._actions = _options.actions_array(actions, self.num_envs, single=False)

        def step_wait(self):
            if self._actions is None:
                raise ValueError("actions: step_wait() called without step_async()")
            actions, self._actions = self._actions, None
            r = self._batch.step(actions)
            terminated, truncated = r["terminated"], r["truncated"]
            done = terminated | truncated
            infos = _infos.sb3_infos(r["info"], terminated, truncated, round(time.time() - self._t0, 6))
            for i in np.flatnonzero(done):
                self.reset_infos[i] = {}
            return r["obs"], r["rewards"].astype(np.float32), done, infos

        def close(self) -> None:
            """Closes the remote sessions and the Zenoh sessions."""
            self._batch.close()

        def get_attr(self, attr_name: str, indices=None) -> list[Any]:
            out = []
            for i in self._get_indices(indices):
                if attr_name in self._env_attrs[i]:
                    out.append(self._env_attrs[i][attr_name])
                elif attr_name in self._FIXED:
                    out.append(getattr(self, attr_name))
                else:
                    raise AttributeError(f"RemoteVecEnv envs have no attribute {attr_name!r}")
            return out

        def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
            if attr_name in self._FIXED:
                raise AttributeError(f"{attr_name!r} is fixed at construction")
            for i in self._get_indices(indices):
                self._env_attrs[i][attr_name] = value

        def env_method(self, method_name: str, *method_args: Any, indices=None, **method_kwargs: Any) -> list[Any]:
            if method_name == "get_wrapper_attr":
                return self.get_attr(*method_args, indices=indices, **method_kwargs)
            raise AttributeError(f"RemoteVecEnv envs have no method {method_name!r} (get_wrapper_attr)")

        def env_is_wrapped(self, wrapper_class: type, indices=None) -> list[bool]:
            return [False for _ in self._get_indices(indices)]

        def get_images(self):
            raise NotImplementedError("remote envs do not render")
