"""Native step outputs to the info conventions of each front end.

The native ``VecEnv.step`` returns per-env arrays (``jerk``, ``base_current``,
``clamp_load_ref``, ``reset_in_step``) and, when episodes end, ``final_obs`` and ``summary``
arrays; the remote client rebuilds that layout from its replies (:func:`summary_arrays`). A
single env's info is a dict of Python scalars; the vector env's is that dict batched exactly as
``gymnasium.vector.VectorEnv._add_info`` batches the infos of N single envs (``_key`` masks,
``final_obs``/``final_info`` in same-step autoreset), so that both give equal results.
"""

from __future__ import annotations

import math
import time
from typing import Any, Mapping

import numpy as np

from . import _native

#: Names of the failure codes of ``summary["failure"]`` (code ``k`` is ``FAILURES[k]``).
FAILURES = tuple(_native.FAILURE_NAMES)

#: The engagement cost's terms (``env_core::metrics::COST_TERMS``, the episode record), as
#: ``cost_<term>`` summary entries beside ``cost`` (their sum); computed by the core, never here.
COST_TERMS = tuple(f"cost_{term[0]}" for term in _native.COST_TERMS)
#: The episode record's metrics by kind (``env_core::metrics::METRICS``), in its order.
_METRICS = tuple((name, kind) for name, _unit, _label, kind in _native.METRICS)
#: Summary entries that exist only for some episodes (NaN natively): absent keys in infos.
OPTIONAL = tuple(name for name, kind in _METRICS if kind == "optional")
_BOOL = ("success",) + tuple(name for name, kind in _METRICS if kind == "flag")
_FLOAT = (
    ("episode_return",)
    + tuple(name for name, kind in _METRICS if kind in ("value", "count"))
    + ("cost",)
    + COST_TERMS
)
#: Per-step entries (``base_current`` and ``clamp_load_ref`` in residual mode only).
STEP_KEYS = ("jerk", "base_current", "clamp_load_ref")
_STEP_MASKS = tuple((key, f"_{key}") for key in STEP_KEYS)


def step_row(info: dict[str, Any], i: int) -> dict[str, Any]:
    """The per-step info of env ``i``."""
    out: dict[str, Any] = {}
    for key in STEP_KEYS:
        if key in info:
            v = float(info[key][i])
            if not math.isnan(v):
                out[key] = v
    return out


def summary_row(summary: dict[str, np.ndarray], i: int) -> dict[str, Any]:
    """The end-of-episode info of env ``i``: outcome, return, length and metrics."""
    out: dict[str, Any] = {key: bool(summary[key][i]) for key in _BOOL}
    out["is_success"] = out["success"]  # the name stable-baselines3 and Gymnasium tools read
    out["failure"] = FAILURES[int(summary["failure"][i])]
    out["episode_length"] = int(summary["episode_length"][i])
    for key in _FLOAT:
        out[key] = float(summary[key][i])
    for key in OPTIONAL:
        v = float(summary[key][i])
        if not math.isnan(v):
            out[key] = v
    return out


def summary_arrays(rows: Mapping[int, Mapping[str, Any]], num_envs: int) -> dict[str, np.ndarray]:
    """The native ``summary`` arrays from serialised ``EpisodeSummary`` records (the JSON of
    the Zenoh protocol) of the envs in ``rows``; other rows hold placeholders."""
    n = num_envs
    out: dict[str, np.ndarray] = {key: np.zeros(n, dtype=np.bool_) for key in _BOOL}
    out["failure"] = np.zeros(n, dtype=np.uint8)
    out["episode_length"] = np.zeros(n, dtype=np.int64)
    for key in _FLOAT + OPTIONAL:
        out[key] = np.full(n, np.nan)
    for i, s in rows.items():
        cost = s.get("cost") or {}
        flat = {**s["metrics"], **s, "cost": cost.get("total")}
        flat.update({f"cost_{k}": v for k, v in cost.items() if k != "total"})
        for key in _BOOL:
            out[key][i] = bool(flat[key])
        out["failure"][i] = FAILURES.index(s["failure"] or "none")
        out["episode_length"][i] = int(s["length"])
        for key in _FLOAT + OPTIONAL:
            if flat.get(key) is not None:
                out[key][i] = float(flat[key])
    return out


def ended(info: dict[str, Any]) -> bool:
    """Whether an episode ended in the step of ``info``: the native step and the remote
    client add ``summary`` (and ``final_obs``) exactly then. A dict look-up: cheaper than any
    NumPy call on the done mask (BENCHMARKS.md, the fronts at N = 64)."""
    return "summary" in info


def step_ends(
    info: dict[str, Any], terminated: np.ndarray, truncated: np.ndarray
) -> tuple[np.ndarray, bool]:
    """The done mask ``terminated | truncated`` of a step and whether an episode ended in it
    (:func:`ended`); the mask is ``terminated`` itself where none did (all false)."""
    if ended(info):
        return terminated | truncated, True
    return terminated, False


def add_sb3_ends(
    infos: list[dict[str, Any]],
    info: dict[str, Any],
    done: np.ndarray,
    terminated: np.ndarray,
    truncated: np.ndarray,
    started: float,
) -> None:
    """Fills SB3's list of infos (one new empty dict per env, the batch's ``empty_infos()``)
    for a step in which an episode ended (``done``: its :func:`step_ends` mask): each ended env gets
    its step and summary infos, the ``terminal_observation``, ``TimeLimit.truncated`` and the
    ``episode`` record that ``Monitor``/``VecMonitor`` write (``t``: seconds since ``started``,
    a ``time.time()``); the others keep ``{}``."""
    elapsed = round(time.time() - started, 6)
    for i in np.flatnonzero(done):
        d = step_row(info, i)
        d.update(summary_row(info["summary"], i))
        d["terminal_observation"] = info["final_obs"][i]
        d["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        d["episode"] = {"r": d["episode_return"], "l": d["episode_length"], "t": elapsed}
        infos[i] = d


def _put(infos: dict[str, Any], key: str, values: np.ndarray, mask: np.ndarray, kind: type) -> None:
    """Adds ``values`` where ``mask`` as ``_add_info`` would (zeros elsewhere, ``_key`` mask)."""
    if not np.count_nonzero(mask):
        return
    if kind is str:
        array = np.full(len(mask), None, dtype=object)
    else:
        array = np.zeros(len(mask), dtype=kind)
    array[mask] = values[mask]
    infos[key] = array
    infos[f"_{key}"] = mask.copy()


def _add_step(
    infos: dict[str, Any], info: dict[str, Any], mask: np.ndarray, complete: tuple[str, ...]
) -> None:
    """Adds the per-step entries of the rows in ``mask``, a fresh array the infos may keep;
    ``complete``: the keys whose native arrays hold every row, given only where ``mask`` holds
    every row (the native step's ``complete``)."""
    # On most steps the native (fresh) arrays are the entries as they are, which saves most of
    # the front's Python time per step at N = 64 (BENCHMARKS.md). The first such entry takes
    # `mask` itself (the caller's fresh array), the others copies.
    own_mask = True
    for key, mask_key in _STEP_MASKS:
        if key in info:
            values = info[key]
            if key in complete:
                infos[key], infos[mask_key] = values, mask if own_mask else mask.copy()
                own_mask = False
            else:
                _put(infos, key, values, mask & ~np.isnan(values), float)


def _add_summary(infos: dict[str, Any], summary: dict[str, np.ndarray], mask: np.ndarray) -> None:
    for key in _BOOL:
        _put(infos, key, summary[key], mask, bool)
    _put(infos, "is_success", summary["success"], mask, bool)
    failure = np.array(FAILURES, dtype=object)[summary["failure"]]
    _put(infos, "failure", failure, mask, str)
    _put(infos, "episode_length", summary["episode_length"], mask, int)
    for key in _FLOAT:
        _put(infos, key, summary[key], mask, float)
    for key in OPTIONAL:
        values = summary[key]
        _put(infos, key, values, mask & ~np.isnan(values), float)


def vector_infos(
    info: dict[str, Any], done: np.ndarray, episode_ended: bool, same_step: bool
) -> dict[str, Any]:
    """Batched infos of one vector step; ``done``, ``episode_ended``: the envs whose episode
    ended in it and whether any did (:func:`step_ends`).

    The envs the core reset at the start of the step instead of stepping them (next-step
    autoreset, ``info["reset_in_step"]``) have no step infos, as in ``SyncVectorEnv``.
    """
    stepped = ~info["reset_in_step"]
    # Only the remote client's replies lack the native step's `complete` fact: the general path.
    complete = info.get("complete", ())
    infos: dict[str, Any] = {}
    if not same_step or not episode_ended:
        # Every env that ended here was stepped (next-step mode resets it in the next step).
        _add_step(infos, info, stepped, complete)
        if episode_ended:
            _add_summary(infos, info["summary"], done)
        return infos
    _add_step(infos, info, stepped & ~done, ())
    final_obs = np.full(len(done), None, dtype=object)
    rows = info["final_obs"]
    for i in np.flatnonzero(done):
        final_obs[i] = rows[i]
    infos["final_obs"], infos["_final_obs"] = final_obs, done.copy()
    final_info: dict[str, Any] = {}
    _add_step(final_info, info, done.copy(), ())
    _add_summary(final_info, info["summary"], done)
    infos["final_info"], infos["_final_info"] = final_info, done.copy()
    return infos
