"""``num_envs`` envs sharded over the servers behind some endpoints, offered with the batch
interface of the native ``VecEnv`` (``clutch_env._spec.Batch``) so that the remote fronts are
the local ones over another batch. Every request goes to all shards before any reply is
awaited: the shards step in parallel.
"""

from __future__ import annotations

import json
import os
import signal
import threading
import weakref
from typing import Any, Sequence

import numpy as np

from .. import _infos, _options
from .._spec import SignalRow
from . import _wire
from ._errors import NoServerError, RemoteError
from ._transport import Link, Shard


def shard_sizes(num_envs: int, shards: int) -> list[int]:
    """Envs per shard: as equal as possible, the first shards larger (as the Rust client)."""
    return [num_envs // shards + (1 if k < num_envs % shards else 0) for k in range(shards)]


def _close_all(shards: list[Shard], links: list[Link]) -> None:
    for s in shards:
        s.close()
    for link in links:
        link.close()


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
        self.links: list[Link] = []
        self.shards: list[Shard] = []
        self._finalizer = weakref.finalize(self, _close_all, self.shards, self.links)
        _install_sigterm()
        _OPEN.add(self)
        try:
            found: list[tuple[Link, str]] = []
            seen: set[str] = set()
            for ep in endpoints:
                link = Link(ep, zenoh_config)
                self.links.append(link)
                for name in link.discover(prefix, timeout):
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
                    self.shards.append(Shard(link, prefix, name, size, offset, config, timeout))
                offset += size
            self._check_same_spec()
        except BaseException:
            self.close()
            raise
        #: The spec of the first shard (the others agree).
        self.spec: dict[str, Any] = self.shards[0].spec
        self.obs_dim = int(self.spec["obs_dim"])
        #: Action entries per env (2 in ``coordinated`` mode), as the servers' spec says.
        self.action_dim = int(self.spec["action"]["shape"][0])

    def _check_same_spec(self) -> None:
        """Servers of other versions could resolve the same options differently, and servers
        older than the reset-in-step flag cannot say which envs were reset in a step."""
        first = self.shards[0]
        for s in self.shards:
            if "signals" not in s.spec["action"]:
                raise RemoteError(
                    f"server {s.server!r} is older than this client (its spec has no action "
                    "signals, its steps no reset-in-step flag): update clutch-zenoh-server"
                )
        for s in self.shards[1:]:
            for part in ("config", "observation", "action"):
                if s.spec[part] != first.spec[part]:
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
        return _wire.signal_rows(self.spec["observation"])

    def action_signals(self) -> list[SignalRow]:
        return _wire.signal_rows(self.spec["action"])

    def _split(self, values: Any) -> list[Any]:
        out, at = [], 0
        for s in self.shards:
            out.append(values[at:at + s.num_envs])
            at += s.num_envs
        return out

    def reset_each(self, seeds: Sequence[int | None], mask: np.ndarray | None = None,
                   stream_offset: int = 0) -> np.ndarray:
        """Resets the envs of ``mask`` (all without), env ``i`` reseeded from the stream
        ``(seeds[i], stream_offset + i)`` where given; every env's observation."""
        masks = self._split(mask) if mask is not None else [None] * len(self.shards)
        pending = [
            s.begin(_wire.RESET, **_wire.reset_parts(sd, m, stream_offset + s.offset))
            for s, sd, m in zip(self.shards, self._split(list(seeds)), masks)
        ]
        obs = [_wire.observations(s.finish(p)) for s, p in zip(self.shards, pending)]
        return np.concatenate(obs).astype(np.float32, copy=True)

    def step(self, actions: np.ndarray, float32_rewards: bool = False
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every env; ``(obs, rewards, terminated, truncated, info)`` with ``info`` in
        the layout of the native step (``_infos``). ``actions``: ``num_envs × action_dim``
        entries, env by env (as the native batch takes them)."""
        rows = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, self.action_dim)
        pending = [s.begin(_wire.STEP, **_wire.step_parts(a))
                   for s, a in zip(self.shards, self._split(rows))]
        parts = []
        summaries: dict[int, dict[str, Any]] = {}
        for s, p in zip(self.shards, pending):
            r = _wire.parse_step(s.finish(p))
            for e in r["episodes"]:
                summaries[s.offset + int(e["env"])] = e["summary"]
            parts.append(r)

        def joined(key: str) -> np.ndarray:
            return np.concatenate([p[key] for p in parts])

        info = {k: joined(k) for k in (*_infos.STEP_KEYS, "reset_in_step") if k in parts[0]}
        if summaries:
            info["final_obs"] = np.concatenate(
                [p.get("final_obs", np.zeros((len(p["rewards"]), self.obs_dim), np.float32)) for p in parts]
            ).astype(np.float32, copy=True)
            info["summary"] = _infos.summary_arrays(summaries, self.num_envs)
        rewards = joined("rewards").astype(np.float32 if float32_rewards else np.float64, copy=True)
        obs = joined("obs").astype(np.float32, copy=True)
        return obs, rewards, joined("terminated"), joined("truncated"), info

    def empty_infos(self) -> list[dict[str, Any]]:
        """``num_envs`` new empty dicts (SB3's infos of a step in which no episode ended)."""
        return [{} for _ in range(self.num_envs)]

    # -- remote only ----------------------------------------------------------------------
    def snapshot(self) -> list[str]:
        """The state of every shard (JSON texts)."""
        return [bytes(s.call(_wire.SNAPSHOT).body).decode() for s in self.shards]

    def restore(self, snapshots: Sequence[str]) -> np.ndarray:
        """Puts every shard back to its snapshot; the observations there."""
        if isinstance(snapshots, str) or len(snapshots) != len(self.shards):
            got = "a single text" if isinstance(snapshots, str) else f"{len(snapshots)} texts"
            raise _options.invalid_input(
                "snapshot", f"{got} for {len(self.shards)} shards: pass what snapshot() returned"
            )
        obs = [_wire.observations(s.call(_wire.RESTORE, body=text.encode()))
               for s, text in zip(self.shards, snapshots)]
        return np.concatenate(obs).astype(np.float32, copy=True)

    def close(self) -> None:
        self._finalizer()
