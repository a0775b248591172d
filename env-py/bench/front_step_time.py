"""Time per step of one Python front at N = 1 (best of 5 runs of 5000 steps, microseconds).

Run in two venvs (old and new build) alternately to compare them on a loaded machine:

    python env-py/bench/front_step_time.py sb3      # stable-baselines3 ClutchVecEnv
    python env-py/bench/front_step_time.py vector   # Gymnasium ClutchVectorEnv
"""

from __future__ import annotations

import sys
import time

import numpy as np

from clutch_env import ClutchVectorEnv
from clutch_env.sb3 import ClutchVecEnv


def main() -> None:
    which = sys.argv[1] if len(sys.argv) > 1 else "vector"
    if which == "sb3":
        env = ClutchVecEnv(1, seed=0)
        env.reset()
    else:
        env = ClutchVectorEnv(1)
        env.reset(seed=0)
    action = np.full((1, 1), -1 / 3, dtype=np.float32)
    runs = []
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(5000):
            env.step(action)
        runs.append((time.perf_counter() - start) / 5000 * 1e6)
    print(f"{min(runs):.2f}")


if __name__ == "__main__":
    main()
