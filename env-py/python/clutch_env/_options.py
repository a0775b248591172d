"""Keyword options to the JSON configuration of the native core, checked on the way.

The option names are the fields of ``env_core::EnvConfig`` (``clutch_env.default_options()``
lists them with their defaults); the Rust core validates the values and names the option in
every error. This module only catches what cannot reach Rust as JSON: unknown top-level names,
Python objects that are not JSON data, and non-finite floats.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any, Mapping

import numpy as np

from . import _native

#: Every option with its default (the fields of ``env_core::EnvConfig``).
DEFAULTS: dict[str, Any] = json.loads(_native.default_config_json())

#: Options that are not part of the native configuration.
_FRONT_OPTIONS = ("render_mode", "autoreset_mode", "seed", "env_index")


def jsonable(value: Any, path: str) -> Any:
    """``value`` as JSON data (lists, dicts, str, int, float, bool, None)."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, np.integer)) and not isinstance(value, np.bool_):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (float, np.floating)):
        f = float(value)
        if not math.isfinite(f):
            e = _native.InvalidParamsError(f"invalid parameters: {path} = {f}: must be finite")
            e.errors = [(path, str(f), "must be finite")]
            raise e
        return f
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise _native.InvalidTypeError(
                    f"option `{path}`: keys must be strings, got {type(k).__name__} {k!r}"
                )
            out[k] = jsonable(v, f"{path}.{k}")
        return out
    if isinstance(value, (list, tuple, np.ndarray)):
        return [jsonable(v, f"{path}[{i}]") for i, v in enumerate(value)]
    raise _native.InvalidTypeError(
        f"option `{path}`: {type(value).__name__} is not a valid option value"
    )


def build(options: Mapping[str, Any], *, where: str) -> tuple[str, str | None]:
    """JSON text of the native configuration and the parameter file path, from keyword options.

    ``params`` may be a dict (any subset of the parameter fields) or a path to a ``.toml`` /
    ``.json`` file; ``randomization`` may be a dict of ranges or ``"nominal"`` (the documented
    ranges of ``env_core::Randomization::nominal``).
    """
    config: dict[str, Any] = {}
    params_path = None
    for name, value in options.items():
        if name not in DEFAULTS:
            known = ", ".join(sorted([*DEFAULTS, *_FRONT_OPTIONS]))
            raise _native.InvalidTypeError(
                f"{where}() got an unknown option `{name}` (options: {known})"
            )
        if name == "params" and isinstance(value, (str, os.PathLike)):
            params_path = os.fspath(value)
            continue
        if name == "randomization" and isinstance(value, str):
            if value != "nominal":
                raise _native.ParseError(
                    f"option `randomization`: `{value}` is not a preset (use \"nominal\" or a dict)"
                )
            value = json.loads(_native.nominal_randomization_json())
        if name == "params" and value is not None and not isinstance(value, Mapping):
            raise _native.InvalidTypeError(
                f"option `params`: expected a dict or a file path, got {type(value).__name__}"
            )
        if value is None and name in ("params", "randomization"):
            continue
        config[name] = jsonable(value, name)
    return json.dumps(config), params_path


def invalid_input(field: str, reason: str) -> Exception:
    """``InvalidInputError`` (a ``ValueError``) about argument ``field``."""
    e = _native.InvalidInputError(f"{field}: {reason}")
    e.field = field
    return e


def invalid_type(field: str, reason: str) -> Exception:
    """``InvalidTypeError`` (a ``TypeError``) about argument ``field``."""
    e = _native.InvalidTypeError(f"{field}: {reason}")
    e.field = field
    return e


def check_seed(seed: Any, name: str = "seed") -> int | None:
    """A seed: ``None`` or an integer in ``[0, 2**64)``."""
    if seed is None:
        return None
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise invalid_type(name, f"must be an int or None, got {type(seed).__name__}")
    seed = int(seed)
    if not 0 <= seed < 2**64:
        raise invalid_input(name, f"{seed} must lie in [0, 2**64)")
    return seed


def fill_seeds(seeds: list[int | None], rng: np.random.Generator) -> list[int]:
    """``seeds`` with every ``None`` replaced by a random seed drawn from ``rng``."""
    return [int(rng.integers(2**63)) if s is None else s for s in seeds]


def check_count(value: Any, name: str, low: int = 1, high: int = 1 << 20) -> int:
    """A count in ``[low, high]``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise invalid_type(name, f"must be an int, got {type(value).__name__}")
    if not low <= int(value) <= high:
        raise invalid_input(name, f"{value} must lie in [{low}, {high}]")
    return int(value)


def check_render_mode(render_mode: Any, modes: list[str]) -> str | None:
    """``None`` or one of ``modes``."""
    if render_mode is not None and render_mode not in modes:
        raise invalid_input("render_mode", f"{render_mode!r} must be None or one of {modes}")
    return render_mode


def actions_array(actions: Any, num_envs: int, *, single: bool) -> np.ndarray:
    """Contiguous float32 actions of ``num_envs`` entries; a clear error otherwise.

    Accepted: any real numeric array (or sequence, or a scalar for one env) of shape
    ``(num_envs, 1)`` or ``(num_envs,)`` (``(1,)`` or ``()`` for a single env). NaN is
    rejected by the core, which then leaves the env untouched.
    """
    a = np.asarray(actions)
    if a.dtype.kind not in "fiu":
        raise invalid_type("actions", f"dtype {a.dtype} is not a real number type (use float32)")
    shapes = [(1,), ()] if single else [(num_envs, 1), (num_envs,)]
    if a.shape not in shapes:
        expected = " or ".join(str(s) for s in shapes)
        raise invalid_input("actions", f"shape {a.shape}, expected {expected}")
    return np.ascontiguousarray(a, dtype=np.float32).reshape(num_envs)
