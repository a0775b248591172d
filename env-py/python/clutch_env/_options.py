"""Keyword options to the configuration of the native core, checked on the way, and the
argument checks every front shares.

The option names are the fields of ``env_core::EnvConfig`` (``clutch_env.default_options()``
lists them with their defaults); the Rust core validates the values and names the option in
every error. This module only catches what cannot reach Rust as JSON: unknown top-level names,
Python objects that are not JSON data, and non-finite floats. Every front, local or remote,
builds its configuration here (:func:`native_config`).
"""

from __future__ import annotations

import json
import math
import os
from typing import Any, Mapping

import numpy as np
from gymnasium.vector import AutoresetMode

from . import _native

#: Every option with its default (the fields of ``env_core::EnvConfig``).
DEFAULTS: dict[str, Any] = json.loads(_native.default_config_json())

#: Where the arguments that some fronts take (and others do not) belong, for the error of a
#: front that does not take them.
_ELSEWHERE = {
    "autoreset_mode": "it is an argument of the vector envs: ClutchVectorEnv(autoreset_mode=...) "
    "and gym.make_vec(..., vectorization_mode=\"vector_entry_point\", autoreset_mode=...) take "
    "it as a keyword, vectorization_mode=\"sync\"/\"async\" as "
    "vector_kwargs={\"autoreset_mode\": ...}",
    "seed": "seed episodes with reset(seed=...) (in every vectorisation mode); ClutchVecEnv "
    "(SB3) also takes seed=",
    "num_envs": "it is an argument of the vector envs (ClutchVectorEnv, ClutchVecEnv, gym.make_vec)",
    "env_index": "it is an argument of ClutchEnv (a vector env numbers its envs itself)",
    "render_mode": "this front does not render",
}


def jsonable(value: Any, path: str) -> Any:
    """``value`` as JSON data (lists, dicts, str, int, float, bool, None)."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, np.integer)) and not isinstance(value, np.bool_):
        i = int(value)
        # JSON carries it, but the core reads integers as 64-bit: the class of an
        # out-of-range value (as `threads=-1` is), not a float's type error.
        if not -(2**63) <= i < 2**64:
            raise invalid_param(path, i, "must be a 64-bit integer, in [-2**63, 2**64)")
        return i
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (float, np.floating)):
        f = float(value)
        if not math.isfinite(f):
            raise invalid_param(path, f, "must be finite")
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


def invalid_param(path: str, value: Any, reason: str) -> Exception:
    """``InvalidParamsError`` of one option value, worded as the core's."""
    e = _native.InvalidParamsError(f"invalid parameters: {path} = {value}: {reason}")
    e.errors = [(path, str(value), reason)]
    return e


def build(
    options: Mapping[str, Any], *, where: str, arguments: tuple[str, ...] = ()
) -> tuple[dict[str, Any], str | None]:
    """The native configuration (JSON data) and the parameter file path of keyword options.

    ``params`` may be a dict (any subset of the parameter fields) or a path to a ``.toml`` /
    ``.json`` file; ``randomization`` may be a dict of ranges, ``"nominal"`` (the documented
    ranges of ``env_core::Randomization::nominal``) or ``"task"`` (the documented ranges of the
    ``task`` option's task, ``env_core::Randomization::for_task``). ``arguments``: the front's own keyword
    arguments, listed beside the options in the error about an unknown name.
    """
    config: dict[str, Any] = {}
    params_path = None
    for name, value in options.items():
        if name not in DEFAULTS:
            raise unknown_option(name, where, arguments)
        if name == "params" and isinstance(value, (str, os.PathLike)):
            params_path = os.fspath(value)
            continue
        if name == "randomization" and isinstance(value, str):
            if value == "nominal":
                value = json.loads(_native.nominal_randomization_json())
            elif value == "task":
                # The documented ranges of the task these options name.
                value = json.loads(_native.task_randomization_json(str(options.get("task", "engagement"))))
            else:
                raise _native.ParseError(
                    f"option `randomization`: `{value}` is not a preset (use \"nominal\", \"task\" or a dict)"
                )
        if name == "params" and value is not None and not isinstance(value, Mapping):
            raise _native.InvalidTypeError(
                f"option `params`: expected a dict or a file path, got {type(value).__name__}"
            )
        if value is None and name in ("params", "randomization"):
            continue
        config[name] = jsonable(value, name)
    return config, params_path


def unknown_option(name: str, where: str, arguments: tuple[str, ...] = ()) -> Exception:
    """The ``InvalidTypeError`` of an unknown keyword ``name`` of front ``where``: where the
    name belongs if another front takes it, and the names ``where`` takes (never ``name``)."""
    valid = sorted(({*DEFAULTS, *arguments} - {"autoreset"}) - {name})
    hint = f": {_ELSEWHERE[name]}" if name in _ELSEWHERE else ""
    e = _native.InvalidTypeError(
        f"{where}() got an unknown option `{name}`{hint} (its options: {', '.join(valid)})"
    )
    e.field = name
    return e


def front_arguments(init: Any) -> tuple[str, ...]:
    """The named keyword arguments of a front's ``__init__`` (those beside its options)."""
    import inspect

    return tuple(
        p.name
        for p in list(inspect.signature(init).parameters.values())[1:]
        if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
    )


def native_config(
    options: Mapping[str, Any],
    *,
    where: str,
    autoreset: str,
    why: str,
    defaults: Mapping[str, Any] | None = None,
    arguments: tuple[str, ...] = (),
) -> tuple[dict[str, Any], str | None]:
    """The configuration of a front: its keyword ``options`` over the front's ``defaults``,
    with the ``autoreset`` rule the front implements (``why`` says how to choose it: the
    error when ``options`` try to set it)."""
    if "autoreset" in options:
        raise invalid_input("autoreset", why)
    config, params_path = build({**(defaults or {}), **options}, where=where, arguments=arguments)
    config["autoreset"] = autoreset
    return config, params_path


def open_native(num_envs: int, options: Mapping[str, Any], **front: Any) -> _native.VecEnv:
    """The native batch of a local front (``front``: the arguments of :func:`native_config`)."""
    config, params_path = native_config(options, **front)
    return _native.VecEnv(json.dumps(config), num_envs, 0, params_path)


def portable_config(options: Mapping[str, Any], **front: Any) -> dict[str, Any]:
    """:func:`native_config` for a batch that cannot read this machine's files (a remote
    server): a ``params`` file is read here, by the parser the local fronts use."""
    config, params_path = native_config(options, **front)
    if params_path is not None:
        config["params"] = params_file(params_path)
    return config


def params_file(path: str) -> dict[str, Any]:
    """Every plant parameter, from a ``.toml``/``.json`` file over the defaults (read and
    checked natively: the errors of a local front given that file)."""
    # The native layer reads parameter files only when it builds a batch: one env is enough.
    batch = _native.VecEnv(json.dumps({"threads": 1}), 1, 0, path)
    return json.loads(batch.config_json)["params"]


#: The native ``autoreset`` option of each Gymnasium autoreset mode.
AUTORESET_OPTIONS = {
    AutoresetMode.NEXT_STEP: "next_step",
    AutoresetMode.SAME_STEP: "same_step",
    AutoresetMode.DISABLED: "disabled",
}


def parse_autoreset_mode(mode: Any) -> AutoresetMode:
    """An ``AutoresetMode`` from the enum, its value (``"NextStep"``) or a snake-case name."""
    if isinstance(mode, AutoresetMode):
        return mode
    if isinstance(mode, str):
        for m, snake in AUTORESET_OPTIONS.items():
            if mode in (m.value, snake, m.name):
                return m
        raise invalid_input(
            "autoreset_mode", f"{mode!r} must be one of {[m.value for m in AUTORESET_OPTIONS]}"
        )
    raise invalid_type("autoreset_mode", f"expected an AutoresetMode, got {type(mode).__name__}")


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


#: NumPy's own float32 dtype: the dtype of every native-order float32 array without metadata
#: (an identity test is half the cost of ``==``; any other float32 dtype takes the general path).
_FLOAT32 = np.dtype(np.float32)


def actions_array(actions: Any, num_envs: int, action_dim: int, *, single: bool) -> np.ndarray:
    """float32 actions for the native step, ``num_envs * action_dim`` entries in C order (it
    reads any shape and layout); a clear error otherwise.

    Accepted: any real numeric array (or sequence) of shape ``(num_envs, action_dim)``
    (``(action_dim,)`` for a single env); with one action entry also ``(num_envs,)`` (a
    scalar for a single env). NaN is rejected by the core, which then leaves the env
    untouched.
    """
    if (
        type(actions) is np.ndarray
        and actions.dtype is _FLOAT32
        and actions.shape == ((action_dim,) if single else (num_envs, action_dim))
    ):
        # The usual input as it is, at a fifth of the general path's cost: the native step
        # copies it in C order whatever its layout.
        return actions
    a = np.asarray(actions)
    if a.dtype.kind not in "fiu":
        raise invalid_type("actions", f"dtype {a.dtype} is not a real number type (use float32)")
    shapes = [(action_dim,)] if single else [(num_envs, action_dim)]
    if action_dim == 1:
        shapes.append(() if single else (num_envs,))
    if a.shape not in shapes:
        expected = " or ".join(str(s) for s in shapes)
        raise invalid_input("actions", f"shape {a.shape}, expected {expected}")
    return np.ascontiguousarray(a, dtype=np.float32).reshape(num_envs * action_dim)
