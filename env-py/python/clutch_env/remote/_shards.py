"""``num_envs`` envs sharded over the servers behind some endpoints, offered with the batch
interface of the native ``VecEnv`` (``clutch_env._spec.Batch``) so that the remote fronts are
the local ones over another batch. The connections, the protocol and the sharding are the
native ``RemoteShards``: zenoh-bridge's Rust client bound into the package, the one
implementation both fronts use; this module checks arguments as the local fronts do and lays
out the infos. Every request goes to all shards before any reply is awaited: the shards step
in parallel.
"""

from __future__ import annotations

import json
import os
import signal
import threading
import weakref
from typing import Any, Mapping, NamedTuple, Sequence

import numpy as np

from .. import _infos, _options
from .._native import RemoteShards
from .._spec import SignalRow
from ._errors import RemoteError


def shard_sizes(num_envs: int, shards: int) -> list[int]:
    """Envs per shard: as equal as possible, the first shards larger (as the Rust client)."""
    return [num_envs // shards + (1 if k < num_envs % shards else 0) for k in range(shards)]


class Shard(NamedTuple):
    """One shard: its server, session, envs ``offset .. offset + num_envs``, endpoint."""

    server: str
    session_id: str
    offset: int
    num_envs: int
    endpoint: str
    native: RemoteShards
    index: int

    def lost(self) -> bool:
        """Whether the shard's server is lost: its liveliness token disappeared and a
        liveliness query finds none left (sticky)."""
        return self.native.lost(self.index)


def signal_rows(space: dict[str, Any]) -> list[SignalRow]:
    """The ``(name, unit, scale, low, high)`` rows of a spec's observation or action."""
    return [(s["name"], s["unit"], float(s["scale"]), float(s["low"]), float(s["high"]))
            for s in space["signals"]]


def _zenoh_config(extra: Any) -> tuple[str | None, str | None]:
    """``zenoh_config`` as the native client takes it: a JSON5 file path, or the JSON of a
    dict of config keys."""
    if extra is None:
        return None, None
    if isinstance(extra, (str, os.PathLike)):
        return os.fspath(extra), None
    if isinstance(extra, Mapping):
        return None, json.dumps(dict(extra))
    raise _options.invalid_type("zenoh_config", f"must be a JSON5 file path or a dict of Zenoh config keys, got {extra!r}")


def _close_native(native: list[RemoteShards]) -> None:
    for n in native:
        n.close()


#: Every open batch, closed on SIGTERM.
_OPEN: "weakref.WeakSet[RemoteBatch]" = weakref.WeakSet()
_TERM_INSTALLED = False


def _on_sigterm(signum: int, frame: Any) -> None:
    """Closes every open batch's sessions, then terminates as SIGTERM would have."""
    for batch in list(_OPEN):
        try:
            batch.close()
        except Exception:  # noqa: BLE001 - best effort while terminating
            pass
    signal.signal(signum, signal.SIG_DFL)
    os.kill(os.getpid(), signum)


def _install_sigterm() -> None:
    """Closes the sessions on SIGTERM when the program has no SIGTERM handler of its own
    (SIGINT raises ``KeyboardInterrupt``: the sessions close at interpreter exit)."""
    global _TERM_INSTALLED
    if _TERM_INSTALLED or threading.current_thread() is not threading.main_thread():
        return
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _on_sigterm)
    _TERM_INSTALLED = True


class RemoteBatch:
    """``num_envs`` envs on the servers behind ``endpoints`` (or those of ``servers``, in that
    order): shard ``k`` holds envs ``a_k .. a_k + m_k`` with the random streams those envs
    have in one local batch (PROTOCOL.md § Sharding)."""

    def __init__(self, endpoints: str | Sequence[str], num_envs: int, config: dict[str, Any], *,
                 servers: Sequence[str] | None, prefix: str, timeout: float, zenoh_config: Any):
        if isinstance(endpoints, str):
            endpoints = [endpoints]
        if not isinstance(endpoints, Sequence) or not all(isinstance(e, str) for e in endpoints):
            raise _options.invalid_type("endpoints", f"must be a Zenoh locator or a list of them, got {endpoints!r}")
        if not endpoints:
            raise _options.invalid_input("endpoints", "give at least one Zenoh endpoint, e.g. 'tcp/127.0.0.1:7447'")
        self.num_envs = num_envs
        config_file, config_keys = _zenoh_config(zenoh_config)
        _install_sigterm()
        native = RemoteShards(list(endpoints), num_envs, json.dumps(config),
                              None if servers is None else list(servers), prefix, float(timeout),
                              config_file, config_keys)
        self._native = native
        self._finalizer = weakref.finalize(self, _close_native, [native])
        _OPEN.add(self)
        self.shards = [Shard(*row, native, k) for k, row in enumerate(native.shards)]
        self._specs = [json.loads(text) for text in native.spec_jsons()]
        try:
            self._check_same_spec()
        except BaseException:
            self.close()
            raise
        #: The spec of the first shard (the others agree).
        self.spec: dict[str, Any] = self._specs[0]
        self.obs_dim = int(self.spec["obs_dim"])
        #: Action entries per env (2 in ``coordinated`` mode), as the servers' spec says.
        self.action_dim = int(self.spec["action"]["shape"][0])

    def _check_same_spec(self) -> None:
        """Servers of other versions could resolve the same options differently."""
        first, first_spec = self.shards[0], self._specs[0]
        for s, spec in zip(self.shards[1:], self._specs[1:]):
            for part in ("config", "observation", "action"):
                if spec[part] != first_spec[part]:
                    raise RemoteError(
                        f"servers {first.server!r} and {s.server!r} disagree on the {part} of the "
                        "same options (different server versions?): one vector needs equal shards"
                    )

    # -- the batch interface of the native VecEnv -----------------------------------------
    @property
    def config_json(self) -> str:
        """The resolved options (every field), as the servers have them."""
        return json.dumps(self.spec["config"])

    def signals(self) -> list[SignalRow]:
        return signal_rows(self.spec["observation"])

    def action_signals(self) -> list[SignalRow]:
        return signal_rows(self.spec["action"])

    def reset_each(self, seeds: Sequence[int | None], mask: np.ndarray | None = None,
                   stream_offset: int = 0) -> np.ndarray:
        """Resets the envs of ``mask`` (all without), env ``i`` reseeded from the stream
        ``(seeds[i], stream_offset + i)`` where given; every env's observation."""
        m = None if mask is None else [bool(x) for x in np.asarray(mask).ravel()]
        obs = self._native.reset_each(list(seeds), m, int(stream_offset))
        return obs.astype(np.float32, copy=False)

    def step(self, actions: np.ndarray, float32_rewards: bool = False
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every env; ``(obs, rewards, terminated, truncated, info)`` with ``info`` in
        the layout of the native step (``_infos``). ``actions``: ``num_envs × action_dim``
        entries, env by env (as the native batch takes them)."""
        flat = np.ascontiguousarray(actions, dtype=np.float32).reshape(-1)
        r = self._native.step(flat)
        info = {k: r[k] for k in (*_infos.STEP_KEYS, "reset_in_step") if k in r}
        if r["episodes"] is not None:
            summaries = {int(e["env"]): e["summary"] for e in json.loads(r["episodes"])}
            info["final_obs"] = r.get("final_obs", np.zeros((self.num_envs, self.obs_dim), np.float32))
            info["summary"] = _infos.summary_arrays(summaries, self.num_envs)
        rewards = r["rewards"].astype(np.float32) if float32_rewards else r["rewards"]
        return r["obs"], rewards, r["terminated"], r["truncated"], info

    def empty_infos(self) -> list[dict[str, Any]]:
        """``num_envs`` new empty dicts (SB3's infos of a step in which no episode ended)."""
        return [{} for _ in range(self.num_envs)]

    # -- remote only ----------------------------------------------------------------------
    def snapshot(self) -> list[str]:
        """The state of every shard (JSON texts)."""
        return self._native.snapshot()

    def restore(self, snapshots: Sequence[str]) -> np.ndarray:
        """Puts every shard back to its snapshot; the observations there."""
        if isinstance(snapshots, str) or len(snapshots) != len(self.shards):
            got = "a single text" if isinstance(snapshots, str) else f"{len(snapshots)} texts"
            raise _options.invalid_input(
                "snapshot", f"{got} for {len(self.shards)} shards: pass what snapshot() returned"
            )
        return self._native.restore([str(text) for text in snapshots])

    def close(self) -> None:
        self._finalizer()
