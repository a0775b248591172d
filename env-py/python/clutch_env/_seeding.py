"""The reset rules of every front, local and remote: which seeds a reset applies and which
envs it selects. The fronts pass the result to their batch's ``reset_each`` (the native
``VecEnv`` or the remote shards), so a seed means the same everywhere: env ``i`` reseeded
with ``s`` restarts from the random stream ``(s, stream_offset + i)``.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping

import numpy as np

from ._options import invalid_input, invalid_type

#: The types a seed list may have (anything else is one seed for every env).
SEED_LISTS = (list, tuple, np.ndarray)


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


def random_seed(rng: np.random.Generator) -> int:
    """A seed drawn from ``rng``."""
    return int(rng.integers(2**63))


class Seeding:
    """The seeds of each reset of ``num_envs`` envs, and whether they have been seeded.

    ``seed`` is one seed for every env (an int or ``None``) or a list of one per env, each an
    int or ``None``; ``None`` keeps the env's stream going. Until a full reset has seeded the
    envs, ``None`` draws a random seed from ``rng`` instead: otherwise every instance would
    replay the construction-time streams (a Gymnasium env reset without a seed for the first
    time is random too).
    """

    def __init__(self, num_envs: int):
        self.num_envs = num_envs
        #: Whether a full reset has given every env a seed.
        self.seeded = False

    def seeds(
        self, seed: Any, rng: Callable[[], np.random.Generator], *, full: bool = True
    ) -> list[int | None]:
        """One seed (or ``None``) per env for a reset of all envs (``full``) or of a mask.

        ``rng`` is called only when a seed must be drawn (a Gymnasium front's ``np_random``
        seeds itself on first use).
        """
        if isinstance(seed, SEED_LISTS):
            if len(seed) != self.num_envs:
                raise invalid_input("seed", f"has {len(seed)} entries for {self.num_envs} envs")
            seeds = [check_seed(s, f"seed[{i}]") for i, s in enumerate(seed)]
            if not self.seeded and None in seeds:
                generator = rng()
                seeds = [random_seed(generator) if s is None else s for s in seeds]
        else:
            one = check_seed(seed)
            if one is None and not self.seeded:
                # One drawn seed, as a Gymnasium vector env seeds all envs from one int.
                one = random_seed(rng())
            seeds = [one] * self.num_envs
        self.seeded = self.seeded or full
        return seeds


def reset_mask(options: Mapping[str, Any] | None, num_envs: int) -> np.ndarray | None:
    """The envs a vector reset selects: ``options["reset_mask"]`` (a bool array of
    ``num_envs`` entries, at least one set), or ``None`` for all; other options are errors."""
    options = dict(options or {})
    mask = options.pop("reset_mask", None)
    if options:
        raise invalid_input("options", f"unknown reset options {sorted(options)} (only reset_mask)")
    if mask is None:
        return None
    if not isinstance(mask, np.ndarray):
        raise invalid_type("reset_mask", f"must be a numpy array, got {type(mask).__name__}")
    if mask.dtype != np.bool_:
        raise invalid_type("reset_mask", f"must have dtype bool, got {mask.dtype}")
    if mask.shape != (num_envs,):
        raise invalid_input("reset_mask", f"shape {mask.shape}, expected ({num_envs},)")
    if not mask.any():
        raise invalid_input("reset_mask", "selects no env")
    return np.ascontiguousarray(mask)
