"""The shipped hyperparameters (``ppo.yml``, ``sac.yml``) in the format of rl-baselines3-zoo.

``python -m rl_zoo3.train --conf-file clutch_env.hyperparams.ppo`` imports the module
``clutch_env.hyperparams.ppo`` and reads its ``hyperparams``: the entries of ``ppo.yml``.
"""

from __future__ import annotations

from importlib import resources
from typing import Any


def load(algo: str) -> dict[str, Any]:
    """The entries of ``<algo>.yml``: Gymnasium id (or the ``train`` CLI's mode) -> hyperparameters."""
    import yaml

    return yaml.safe_load(resources.files(__name__).joinpath(f"{algo}.yml").read_text())
