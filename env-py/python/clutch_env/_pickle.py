"""Pickling of the native fronts (``pickle``, ``copy.deepcopy``, ``AsyncVectorEnv`` and
``SubprocVecEnv`` workers).

The native batch is not a Python object that pickles: a front is rebuilt from the batch's
resolved configuration (every option, the plant parameters included, so that no file is read
again) and, when the native layer offers snapshots (``VecEnv.snapshot_json`` /
``restore_json``), put back to the batch's exact state: plants, generators, episode
clocks. Without them the copy starts with fresh episodes and must be reset before it steps.
The render window or canvas is not copied (a new one opens on the next frame).
"""

from __future__ import annotations

from typing import Any

from . import _native

#: Whether the native batch can be put back to a saved state.
SNAPSHOTS = hasattr(_native.VecEnv, "snapshot_json") and hasattr(_native.VecEnv, "restore_json")


class NativeFront:
    """Mixin of the fronts that own a native ``_batch`` (and maybe a ``_render``)."""

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        batch = state.pop("_batch")
        state.pop("_render", None)
        state["_native_batch"] = {
            "config_json": batch.config_json,
            "num_envs": batch.num_envs,
            "snapshot": batch.snapshot_json() if SNAPSHOTS else None,
        }
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        saved = state.pop("_native_batch")
        batch = _native.VecEnv(saved["config_json"], saved["num_envs"], 0, None)
        if saved["snapshot"] is not None:
            batch.restore_json(saved["snapshot"])
        elif "_needs_reset" in state:
            state["_needs_reset"] = True  # the episode could not be carried over
        self.__dict__.update(state)
        self._batch = batch
        render_mode = state.get("render_mode")
        if render_mode:
            from .render import BatchRender

            self._render = BatchRender(render_mode, batch)
