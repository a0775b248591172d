"""The PPO hyperparameters of ``ppo.yml`` for ``rl_zoo3.train --conf-file clutch_env.hyperparams.ppo``."""

from . import load

#: Gymnasium id -> hyperparameters (the zoo's format).
hyperparams = load("ppo")
