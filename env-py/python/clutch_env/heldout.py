"""The held-out sets of ``evaluate`` (and of the oracle, the demo and training's validation
draw): the paper task's shipped set, a task's seeded draw and the held-out scenario families.
"""

from __future__ import annotations

import json
from importlib import resources
from typing import Any

from . import _options
from ._native import VecEnv, task_randomization_json


def load_scenarios(path: str | None, limit: int | None) -> list[dict[str, Any]]:
    """The held-out scenarios (``limit`` keeps the nominal plant and the first ``limit`` others)."""
    if path is None:
        text = resources.files("clutch_env").joinpath("scenarios/heldout.json").read_text()
    else:
        with open(path) as f:
            text = f.read()
    scenarios = json.loads(text)["scenarios"]
    if limit is not None:
        nominal = [s for s in scenarios if not s["randomized"]]
        scenarios = nominal + [s for s in scenarios if s["randomized"]][:limit]
    return scenarios


#: The held-out scenario families (``scenarios/families/<name>.json``): each an overlay of
#: environment options on the task (``randomization`` ranges and ``params`` change the plants
#: drawn; the other options, e.g. ``sensors``, the environment the policies run in).
FAMILIES = (
    "cold_oil",
    "glazed_lining",
    "heavy_vehicle",
    "sensor_noise_delay",
    "kiss_point_start",
    "high_engine_torque",
    "worn_lining",
    "judder_prone_lining",
)


def load_family(name: str) -> dict[str, Any]:
    """The family file ``name``."""
    if name not in FAMILIES:
        raise _options.invalid_input("families", f"{name!r}: one of {', '.join(FAMILIES)}")
    return json.loads(resources.files("clutch_env").joinpath("scenarios", "families", f"{name}.json").read_text())


def overlaid(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``over`` laid on it, nested dictionaries merged key by key (a family's
    overlay on a task's options)."""
    out = dict(base)
    for k, v in over.items():
        out[k] = overlaid(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def family_options(name: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """The family's plant overlay (``params``, ``randomization``) and environment overlay."""
    options = load_family(name)["options"]
    plant = {k: v for k, v in options.items() if k in ("params", "randomization")}
    return plant, {k: v for k, v in options.items() if k not in plant}


def task_scenarios(
    task: str, plants: int, seed: int, overlay: dict[str, Any] | None = None
) -> list[dict[str, Any]]:
    """The held-out set of ``task``: its nominal plant, then ``plants`` plants drawn from the
    task's randomisation with ``seed`` (the tuner's training plants use other seeds); a
    family's ``overlay`` (``params``, ``randomization``) changes both."""
    overlay = overlay or {}
    nominal = overlaid({"task": task, "threads": 1}, {k: v for k, v in overlay.items() if k == "params"})
    cfg = json.loads(VecEnv(json.dumps(nominal), 1, 0).config_json)
    out = [{"name": "nominal", "randomized": False, "params": cfg["params"]}]
    options = overlaid({"task": task, "threads": 1, "randomization": json.loads(task_randomization_json(task))}, overlay)
    env = VecEnv(json.dumps(options), plants, seed)
    env.reset(seed)
    # The plants the reset drew (the snapshot holds each env's complete parameters).
    for k, p in enumerate(json.loads(env.snapshot_json())["batch"]["params"]):
        out.append({"name": f"{task}-{seed}-{k}", "randomized": True, "params": p})
    return out
