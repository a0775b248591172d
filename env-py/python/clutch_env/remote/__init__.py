"""Remote stepping over Zenoh: environments hosted by ``clutch-zenoh-server`` processes.

- :class:`RemoteVectorEnv`: a ``gymnasium.vector.VectorEnv``, the remote twin of
  :class:`clutch_env.ClutchVectorEnv` (same options, same spaces, same infos; with the same
  seeds, bit-identical trajectories);
- :class:`RemoteVecEnv`: a stable-baselines3 ``VecEnv``, the twin of
  :class:`clutch_env.sb3.ClutchVecEnv`.

Each is its local twin's front (``BatchVectorEnv``, ``BatchVecEnv``: the same option, reset,
seeding, step and info code) over a remote batch instead of the native one.

Both take ``endpoints`` (Zenoh locators such as ``"tcp/127.0.0.1:7447"``): the client opens one
Zenoh session in client mode per endpoint, finds the servers behind it through their
liveliness tokens (``<prefix>/<server>/alive``) and shards the ``num_envs`` envs over all of
them (or over ``servers=[...]``), envs ``a_k .. a_k + m_k`` on shard ``k`` with the random
streams those envs have in one local vector, so that sharding changes nothing but speed. A
step sends every shard's request before it waits for any reply: the shards step in parallel.

Errors: the checks the local fronts make raise the same ``clutch_env`` errors here; the
server's error replies raise :class:`ServerError` (``InvalidRemoteArgumentError``, a
``ValueError``, for bad option values or actions), a missing reply :class:`RemoteTimeoutError`
(a ``TimeoutError``) after ``timeout`` seconds, a server whose liveliness token disappears
:class:`ServerLostError` (a ``ConnectionError``) on the pending or next request, and an
endpoint without a server :class:`NoServerError`, a request larger than the server's
``--max-request-bytes`` :class:`OversizedRequestError` (a ``ValueError``, raised before
sending: Zenoh would drop it without any reply). Sessions are closed by ``close()``, when the
env is garbage-collected and at interpreter exit.

The client is zenoh-bridge's Rust client bound into the package (``clutch_env._native.
RemoteShards``): one implementation of the protocol of ``zenoh-bridge/PROTOCOL.md`` (framing,
code tables, the trust and replay rules, retries, sharding) for the Rust and the Python fronts.
An endpoint ``unixsock-stream/<path>`` (the server's default deployment, :data:`DEFAULT_ENDPOINT`)
is refused with :class:`UntrustedEndpointError` unless its directory is private to this user.

Modules: ``_shards`` (the sharded batch over the native client), ``_wire`` (the protocol's
code tables, from the native client), ``_errors``.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from gymnasium.vector import AutoresetMode

from .. import _options
from ..vector import BatchVectorEnv, parse_autoreset_mode
# Every public name of the former single-module ``clutch_env.remote`` stays importable here.
from ._errors import (  # noqa: F401
    ERROR_CODES,
    InvalidRemoteArgumentError,
    NoServerError,
    OversizedRequestError,
    RemoteError,
    RemoteTimeoutError,
    ServerError,
    ServerLostError,
    UntrustedEndpointError,
)
from .._native import remote_default_endpoint
from ._shards import RemoteBatch, shard_sizes
from ._wire import (  # noqa: F401
    CLOSE, ERROR, INFO, OPEN, PROTOCOL_VERSION, RESET, RESTORE, SNAPSHOT, SPEC, STEP,
)

__all__ = [
    "PROTOCOL_VERSION",
    "InvalidRemoteArgumentError",
    "NoServerError",
    "OversizedRequestError",
    "RemoteError",
    "RemoteTimeoutError",
    "RemoteVecEnv",
    "RemoteVectorEnv",
    "ServerError",
    "ServerLostError",
    "UntrustedEndpointError",
    "DEFAULT_ENDPOINT",
    "shard_sizes",
]

#: The endpoint of the server's default deployment: its Unix-domain socket in a directory only
#: this user may enter (``$XDG_RUNTIME_DIR/clutch-env/clutch.sock``, else
#: ``/tmp/clutch-env-<uid>/clutch.sock``; SECURITY.md § Deployments).
DEFAULT_ENDPOINT: str = remote_default_endpoint()

#: The arguments of the remote batch besides the options (see :class:`RemoteVectorEnv`).
_CONNECTION_DOC = """Arguments beside the options: ``endpoints`` (one Zenoh locator or a list; one client
    session each; :data:`DEFAULT_ENDPOINT` is a server started without ``--listen``), ``servers`` (names to use, in order; default every server found),
    ``prefix`` (``"clutch"``), ``timeout`` (seconds per request, default 10), ``zenoh_config``
    (a JSON5 file or a dict of Zenoh config keys for TLS, user/password, ...; the client
    always runs in client mode on ``endpoints`` unless the dict sets ``mode``)."""


class _Remote:
    """What both remote fronts add to their local twin's: the shards and snapshots."""

    # Until __init__ opens it (the destructors close fronts whose __init__ failed; the batch
    # closes what it opened itself).
    _batch: RemoteBatch | None = None

    @property
    def server_names(self) -> list[str]:
        """The server of each shard."""
        return [s.server for s in self._batch.shards]

    @property
    def session_ids(self) -> list[str]:
        """The session id of each shard."""
        return [s.session_id for s in self._batch.shards]

    def snapshot(self) -> list[str]:
        """The complete remote state (one JSON text per shard), for :meth:`restore`."""
        return self._batch.snapshot()

    def _close_batch(self) -> None:
        if self._batch is not None:
            self._batch.close()


class RemoteVectorEnv(_Remote, BatchVectorEnv):
    __doc__ = f"""``num_envs`` engagement environments hosted by ``clutch-zenoh-server`` processes.

    ``RemoteVectorEnv(endpoints=["tcp/127.0.0.1:7447"], num_envs=N, **options)`` takes the
    options of :class:`clutch_env.ClutchVectorEnv` (``autoreset_mode`` included) and behaves
    as it does: same spaces, infos, autoreset and seeding (``reset(seed=s)``: env ``i`` from
    the stream ``(s, i)``; ``reset(seed=[...])``: one seed per env, ``None`` as locally), so
    that with the same seeds the trajectories are bit-identical, however the envs are sharded.

    {_CONNECTION_DOC}

    Extra methods: :meth:`snapshot` / :meth:`restore` (the remote state, e.g. to branch
    episodes), :attr:`server_names`, :attr:`session_ids`.
    """

    def __init__(self, endpoints: str | Sequence[str], num_envs: int = 1, *,
                 autoreset_mode: Any = AutoresetMode.NEXT_STEP, servers: Sequence[str] | None = None,
                 prefix: str = "clutch", timeout: float = 10.0, zenoh_config: Any = None,
                 **options: Any):
        num_envs = _options.check_count(num_envs, "num_envs")
        mode = parse_autoreset_mode(autoreset_mode)
        config = _options.portable_config(options, **self._front(mode))
        self.render_mode = None
        self._start(RemoteBatch(endpoints, num_envs, config, servers=servers, prefix=prefix,
                                timeout=timeout, zenoh_config=zenoh_config), mode)

    def restore(self, snapshot: Sequence[str]) -> np.ndarray:
        """Puts the envs back to a :meth:`snapshot` of this env (or of one with the same options
        and sharding); returns the observations there."""
        obs = self._batch.restore(snapshot)
        self._needs_reset = False
        return obs

    def close_extras(self, **kwargs: Any) -> None:
        """Closes the remote sessions and the Zenoh sessions."""
        self._close_batch()


# -- stable-baselines3 ----------------------------------------------------------------------
try:
    from ..sb3 import BatchVecEnv
except ImportError:  # pragma: no cover - SB3 is optional
    BatchVecEnv = None

if BatchVecEnv is not None:

    class RemoteVecEnv(_Remote, BatchVecEnv):
        __doc__ = f"""The remote twin of :class:`clutch_env.sb3.ClutchVecEnv` for SB3 algorithms.

        ``RemoteVecEnv(endpoints, num_envs, seed=None, **options)`` with the arguments of
        :class:`RemoteVectorEnv` (episodes reset in the step that ends them, SB3's rule). Infos,
        seeding (``seed(s)`` gives env ``i`` the seed ``s + i`` at the next reset), attributes and
        ``env_method`` (``reset``, ``get_wrapper_attr``) as ``ClutchVecEnv``'s; no rendering.

        {_CONNECTION_DOC}
        """

        def __init__(self, endpoints: str | Sequence[str], num_envs: int = 1, *,
                     seed: int | None = None, servers: Sequence[str] | None = None,
                     prefix: str = "clutch", timeout: float = 10.0, zenoh_config: Any = None,
                     **options: Any):
            num_envs = _options.check_count(num_envs, "num_envs")
            config = _options.portable_config(options, **self._front())
            self.render_mode = None
            batch = RemoteBatch(endpoints, num_envs, config, servers=servers, prefix=prefix,
                                timeout=timeout, zenoh_config=zenoh_config)
            self._start(batch, seed, {"render_modes": []})

        def restore(self, snapshot: Sequence[str]) -> np.ndarray:
            """Puts the envs back to a :meth:`snapshot`; returns the observations there."""
            return self._batch.restore(snapshot)

        def close(self) -> None:
            """Closes the remote sessions and the Zenoh sessions."""
            self._close_batch()

        def get_images(self) -> Sequence[np.ndarray | None]:
            raise NotImplementedError("remote envs do not render")
