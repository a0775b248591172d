"""``python -m clutch_env demo``: one engagement through the Gymnasium front.

``gymnasium.make(ENV_ID)`` with the backstepping controller as the policy (the paper-faithful
task, :data:`clutch_env.PAPER_ENV_ID`: 1 ms steps, direct current command, the nominal plant),
then the episode's engagement metrics with their units.
"""

from __future__ import annotations

import argparse
from typing import Any

#: The final-info entries printed, with their label, unit and scale to that unit.
METRICS = (
    ("engagement_time", "engagement time", "s", 1.0),
    ("dissipated_energy", "dissipated energy", "kJ", 1e-3),
    ("peak_jerk", "peak jerk", "m/s³", 1.0),
    ("rms_jerk", "RMS jerk", "m/s³", 1.0),
    ("shuffle", "shuffle", "%", 1.0),
    ("lurch", "lurch", "m/s²", 1.0),
    ("min_engine_speed", "min engine speed", "rad/s", 1.0),
    ("clamp_load_rms_error", "clamp-load RMS error", "N", 1.0),
    ("duration", "episode duration", "s", 1.0),
)


def run(env_id: str | None = None, seed: int = 0, **options: Any) -> dict[str, Any]:
    """One episode of ``env_id`` under :class:`clutch_env.baselines.Backstepping`; its final info."""
    import gymnasium as gym

    from . import PAPER_ENV_ID
    from .baselines import Backstepping

    env = gym.make(env_id or PAPER_ENV_ID, **options)
    policy = Backstepping(env)
    obs, _ = env.reset(seed=seed)
    start = True
    while True:
        action, _ = policy.predict(obs, episode_start=[start])
        start = False
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            env.close()
            return info


def report(info: dict[str, Any]) -> str:
    """The final info as lines ``label [unit]: value``."""
    outcome = "success" if info["is_success"] else f"no success (failure: {info['failure']})"
    lines = [f"outcome: {outcome}", f"return: {info['episode_return']:.3f}",
             f"steps: {info['episode_length']}"]
    for key, label, unit, scale in METRICS:
        if key in info:
            lines.append(f"{label} [{unit}]: {info[key] * scale:.4g}")
    return "\n".join(lines)


def main(args: argparse.Namespace) -> None:
    from . import PAPER_ENV_ID

    info = run(args.env_id, args.seed)
    print(f"{args.env_id or PAPER_ENV_ID} via gymnasium.make, backstepping policy, seed {args.seed}")
    print(report(info))


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The command line of ``demo``."""
    p.add_argument("--env-id", default=None, help="Gymnasium id (default: the paper-faithful task)")
    p.add_argument("--seed", type=int, default=0, help="reset seed")
