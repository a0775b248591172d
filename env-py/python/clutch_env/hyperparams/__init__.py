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


#: The keys of an entry that the zoo itself reads (the rest are the algorithm's arguments).
ZOO_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "env_kwargs")


def for_sb3(algo: str, env_id: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """The entry of ``env_id`` in ``<algo>.yml`` split as stable-baselines3 takes it: the
    run's settings (``n_envs``, ``n_timesteps``, ``policy``, ``normalize``) and the keyword
    arguments of the algorithm's constructor (``policy_kwargs`` parsed into a dict)."""
    from ..policy import parse_policy_kwargs

    table = load(algo)
    if env_id not in table:
        raise ValueError(f"env_id `{env_id}`: no entry in clutch_env/hyperparams/{algo}.yml "
                         f"(entries: {', '.join(sorted(table))})")
    entry = dict(table[env_id])
    settings = {k: entry.pop(k) for k in ZOO_KEYS if k in entry}
    if isinstance(entry.get("policy_kwargs"), str):
        entry["policy_kwargs"] = parse_policy_kwargs(entry["policy_kwargs"])
    return settings, entry
