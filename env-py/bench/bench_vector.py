"""Env-steps per second of the Python fronts beside native Rust stepping, measured in one run.

For each N, in each of ``--repeats`` rounds (interleaved, so that load from other processes
hits all alike), times

- ``native``: ``_native.bench_native``: ``VecEnv::step`` in a Rust loop, no Python;
- ``ClutchVectorEnv.step`` (Gymnasium, next-step autoreset, dict-of-arrays infos);
- ``native (same-step)`` and ``ClutchVecEnv.step_async/step_wait`` (stable-baselines3,
  same-step autoreset, list-of-dict infos);

all with the default options (``threads = 0``: one worker per core) and one constant action
(``--action``, default -1/3 ≈ 0.5 A: the clutch closes, locks, the episode ends and
autoresets, so every regime of the plant is visited). Reports medians over the rounds of the
rates and of the per-round overhead ``1 - rate_front / rate_native``, and the Python share of
the front's step time (time outside the native ``step`` call, timed inside the same loop: the
overhead without the run-to-run noise of a shared machine). That timing wrapper is Python too,
so its own cost is in the share: each round also runs each front with a second wrapper outside
the timed one, and the median of the rounds' differences (``wrapper``) is that cost, measured.
The share less it is a lower bound of the front's own (the second wrapper's clock reads are all
outside the timed call, the first's partly inside); the share itself is an upper bound.

Run (after ``pip install ./env-py``, a release build):

    python env-py/bench/bench_vector.py
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time

import numpy as np

from clutch_env import ClutchVectorEnv, _native
from clutch_env.sb3 import ClutchVecEnv

#: Steps per timed run for each N (≈ 0.1-0.5 s each on 2 cores).
STEPS = {1: 10000, 64: 1000, 1024: 100}


class _Timed:
    """Wraps the native env: accumulates the time spent inside ``step``."""

    def __init__(self, native):
        self._native, self.inside = native, 0.0
        # The SB3 front's other call per step, bound here: through `__getattr__` each look-up
        # would cost the front's Python share ≈ 1 % at N = 64, which the front never pays.
        self.empty_infos = native.empty_infos

    def step(self, *args):
        t = time.perf_counter()
        out = self._native.step(*args)
        self.inside += time.perf_counter() - t
        return out

    def __getattr__(self, name):
        return getattr(self._native, name)


def native_rate(n: int, steps: int, action: float, autoreset: str) -> float:
    config = json.dumps({"autoreset": autoreset})
    return n * steps / _native.bench_native(config, n, steps, action)


class _Extra(_Timed):
    """A second wrapper outside the timed one: its cost is the timing wrapper's own."""


def front_rate(env, step, n: int, steps: int, action: float, extra: bool = False) -> tuple[float, float]:
    """Rate of ``steps`` calls of ``step`` and the Python share of their time (``extra``: with
    a second wrapper outside the timed one)."""
    timed = _Timed(env._batch)
    env._batch = _Extra(timed) if extra else timed
    actions = np.full((n, 1), action, dtype=np.float32)
    start = time.perf_counter()
    for _ in range(steps):
        step(actions)
    elapsed = time.perf_counter() - start
    env.close()
    return n * steps / elapsed, 1 - timed.inside / elapsed


def vector_rate(n: int, steps: int, action: float, extra: bool = False) -> tuple[float, float]:
    env = ClutchVectorEnv(n)
    env.reset(seed=0)
    return front_rate(env, env.step, n, steps, action, extra)


def sb3_rate(n: int, steps: int, action: float, extra: bool = False) -> tuple[float, float]:
    env = ClutchVecEnv(n, seed=0)
    env.reset()
    return front_rate(env, env.step, n, steps, action, extra)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--sizes", type=int, nargs="+", default=sorted(STEPS))
    p.add_argument("--repeats", type=int, default=15)
    p.add_argument("--action", type=float, default=-1.0 / 3.0)
    p.add_argument("--scale", type=float, default=1.0, help="multiplies the step counts")
    args = p.parse_args()

    print(f"# {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
          f"numpy {np.__version__}, load average {os.getloadavg()[0]:.2f}")
    rows = []
    for n in args.sizes:
        steps = max(1, int(STEPS.get(n, max(1, 100000 // n)) * args.scale))
        native_rate(n, max(1, steps // 5), args.action, "next_step")  # warm-up
        r: dict[str, list[float]] = {k: [] for k in ("native", "vector", "ov_v", "py_v", "wr_v",
                                                      "same", "sb3", "ov_s", "py_s", "wr_s")}
        for _ in range(args.repeats):
            nat = native_rate(n, steps, args.action, "next_step")
            vec, py_v = vector_rate(n, steps, args.action)
            wr_v = vector_rate(n, steps, args.action, extra=True)[1] - py_v
            same = native_rate(n, steps, args.action, "same_step")
            sb3, py_s = sb3_rate(n, steps, args.action)
            wr_s = sb3_rate(n, steps, args.action, extra=True)[1] - py_s
            for k, v in (("native", nat), ("vector", vec), ("ov_v", 1 - vec / nat), ("py_v", py_v),
                         ("wr_v", wr_v), ("same", same), ("sb3", sb3), ("ov_s", 1 - sb3 / same),
                         ("py_s", py_s), ("wr_s", wr_s)):
                r[k].append(v)
        med = {k: statistics.median(v) for k, v in r.items()}
        rows.append((n, steps, med))
        print(f"N={n}: " + ", ".join(f"{k} {v:,.3f}" if k.startswith(("ov", "py", "wr")) else f"{k} {v:,.0f}"
                                     for k, v in med.items()), flush=True)

    print()
    print(f"medians of {args.repeats} interleaved rounds; env-steps/s (one env advanced one 1 ms "
          f"control period); load average after: {os.getloadavg()[0]:.2f}")
    print()
    print("| N | steps/round | native Rust | ClutchVectorEnv | overhead | Python share "
          "| less wrapper | native (same-step) | ClutchVecEnv (SB3) | overhead | Python share "
          "| less wrapper |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for n, steps, m in rows:
        print(f"| {n} | {steps} | {m['native']:,.0f} | {m['vector']:,.0f} | {m['ov_v']:.1%} "
              f"| {m['py_v']:.1%} | {m['py_v'] - m['wr_v']:.1%} | {m['same']:,.0f} "
              f"| {m['sb3']:,.0f} | {m['ov_s']:.1%} | {m['py_s']:.1%} "
              f"| {m['py_s'] - m['wr_s']:.1%} |")


if __name__ == "__main__":
    main()
