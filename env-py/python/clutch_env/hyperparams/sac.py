"""The SAC hyperparameters of ``sac.yml`` for ``rl_zoo3.train --conf-file clutch_env.hyperparams.sac``."""

from . import load

#: Gymnasium id -> hyperparameters (the zoo's format).
hyperparams = load("sac")
