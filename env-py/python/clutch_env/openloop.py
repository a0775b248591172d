"""Open-loop simulation for notebooks: a coil-current profile in, the trajectory out."""

from __future__ import annotations

import json
import os
from typing import Any, Sequence

import numpy as np

from . import _native, _options

#: Built-in current profiles.
BUILTIN_PROFILES = ("fig6",)


def simulate(
    profile: str | os.PathLike | Sequence[tuple[float, float]] | np.ndarray = "fig6",
    *,
    params: dict[str, Any] | str | os.PathLike | None = None,
    initial: str = "closed",
    control_period: float = 1e-3,
    duration: float | None = None,
) -> dict[str, np.ndarray]:
    """Drives one plant open loop with a coil-current profile.

    ``profile``: a built-in name (``"fig6"``, like the paper's Fig. 6 validation current), a
    CSV file with columns ``t,i_c`` [s, A], or ``(t, i_c)`` samples (a sequence of pairs or an
    ``(K, 2)`` array), interpolated linearly and held after the last. ``params``: a dict (any
    subset of the parameter fields) or a ``.toml``/``.json`` file. ``initial``: the actuator's
    start, ``"closed"``, ``"open"`` or ``"kiss_point"``. ``duration`` defaults to the
    profile's last sample time.

    Returns float64 arrays, one entry per control period plus the initial state, named as the
    plant state (docs/MODEL.md symbols, SI units: ``t``, ``i_c``, ``x_c1``, ``n_c``, ``omega_e``,
    ...) and ``line_p{i}``, ``line_q{i}`` for the line modes.
    """
    kwargs: dict[str, Any] = {"control_period": float(control_period), "initial": initial}
    if duration is not None:
        kwargs["duration"] = float(duration)
    if isinstance(profile, str) and profile in BUILTIN_PROFILES:
        kwargs["profile_name"] = profile
    elif isinstance(profile, (str, os.PathLike)):
        with open(profile, encoding="utf-8") as f:
            kwargs["profile_csv"] = f.read()
    else:
        points = np.asarray(profile, dtype=np.float64)
        if points.ndim != 2 or points.shape[1] != 2:
            raise _options.invalid_input(
                "profile", f"shape {points.shape}: expected (K, 2) samples of (t, i_c)"
            )
        kwargs["profile"] = [(float(t), float(i)) for t, i in points]
    if isinstance(params, (str, os.PathLike)):
        kwargs["params_path"] = os.fspath(params)
    elif params is not None:
        config, _ = _options.build({"params": params}, where="simulate")
        kwargs["params_json"] = json.dumps(config["params"])
    return _native.simulate(**kwargs)
