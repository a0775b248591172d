"""End-to-end training throughput: agent steps per second of simulator + learner, one run.

Each measurement is a fresh process (so that JAX's and PyTorch's thread pools never meet)
that builds the residual upshift over tuned slip control on ``--n-envs`` native envs, warms
up (one rollout and update: JIT compilation, allocations), then times ``learn`` over
``--updates`` rollouts and updates. The configurations run interleaved, ``--rounds`` times;
the table gives each one's median and the ratio to SB3 PPO's of the same round (the machine
is shared: medians of interleaved rounds, not single runs). ``sim`` is the simulator alone
(zero actions, the same front): what bounds the others.

    .venv/bin/python env-py/bench/train_throughput.py --rounds 3
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time

#: name -> (algo, backend, history, learner threads of the process)
CONFIGS = {
    "sim": (None, None, 0, 1),
    "sb3 PPO MLP": ("ppo", "sb3", 0, 1),
    "sbx PPO MLP": ("ppo", "sbx", 0, 1),
    "sbx PPO MLP, history 8": ("ppo", "sbx", 8, 1),
    "sb3-contrib RecurrentPPO LSTM": ("recurrent_ppo", "sb3", 0, 1),
}


def measure(name: str, n_envs: int, n_steps: int, updates: int, sim_threads: int) -> float:
    """Agent steps per second of configuration ``name`` (run in this process)."""
    algo, backend, history, _ = CONFIGS[name]
    from clutch_env import policy, train

    if backend == "sbx":
        train.one_xla_thread()
    import numpy as np
    import torch

    from clutch_env.sb3 import ClutchVecEnv

    torch.set_num_threads(1)
    options = {"action_mode": "residual", "action_repeat": 5, "threads": sim_threads,
               **train.task_options("upshift", "slip_control:tuned")}
    venv = ClutchVecEnv(n_envs, seed=0, **options)
    if algo is None:
        venv.reset()
        a = np.zeros((n_envs, 1), np.float32)
        for _ in range(n_steps):
            venv.step(a)
        t = time.perf_counter()
        for _ in range(n_steps * updates):
            venv.step(a)
        return n_envs * n_steps * updates / (time.perf_counter() - t)
    venv = policy.wrap_observations(venv, history)
    policy_kwargs = dict(net_arch=[64, 64], log_std_init=-3.5)
    if algo == "recurrent_ppo":
        policy_kwargs["lstm_hidden_size"] = 64
    kwargs = dict(n_steps=n_steps, batch_size=min(4096, n_envs * n_steps), n_epochs=5, gamma=1.0,
                  policy_kwargs=train.backend_policy_kwargs(algo, backend, policy_kwargs), verbose=0, seed=0)
    model = train.algorithm_class(algo, backend)("MlpLstmPolicy" if algo == "recurrent_ppo" else "MlpPolicy",
                                                 venv, **kwargs)
    model.learn(n_envs * n_steps)  # warm-up: compilation, buffers
    t = time.perf_counter()
    model.learn(n_envs * n_steps * updates, reset_num_timesteps=False)
    return n_envs * n_steps * updates / (time.perf_counter() - t)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--n-envs", type=int, default=256)
    p.add_argument("--n-steps", type=int, default=64, help="rollout length per env")
    p.add_argument("--updates", type=int, default=6, help="timed rollouts and updates")
    p.add_argument("--sim-threads", type=int, default=2, help="threads of the native batch")
    p.add_argument("--configs", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    p.add_argument("--one", default=None, help=argparse.SUPPRESS)  # a worker's configuration
    args = p.parse_args()
    if args.one is not None:
        print(json.dumps(measure(args.one, args.n_envs, args.n_steps, args.updates, args.sim_threads)))
        return
    rates: dict[str, list[float]] = {c: [] for c in args.configs}
    for r in range(args.rounds):
        for c in args.configs:
            out = subprocess.run([sys.executable, __file__, "--one", c, "--n-envs", str(args.n_envs),
                                  "--n-steps", str(args.n_steps), "--updates", str(args.updates),
                                  "--sim-threads", str(args.sim_threads)],
                                 capture_output=True, text=True, check=True)
            rates[c].append(json.loads(out.stdout.strip().splitlines()[-1]))
            print(f"round {r}: {c}: {rates[c][-1]:,.0f} agent steps/s", file=sys.stderr, flush=True)
    ref = rates.get("sb3 PPO MLP")
    print(f"N = {args.n_envs} envs, {args.n_steps} steps per rollout, simulator threads {args.sim_threads}, "
          f"learner 1 thread, {args.rounds} interleaved rounds\n")
    print("| configuration | median agent steps/s | rounds | ratio to SB3 PPO (median of rounds) |")
    print("|---|---:|---|---:|")
    for c, v in rates.items():
        ratio = f"{statistics.median(a / b for a, b in zip(v, ref)):.2f}" if ref else "–"
        print(f"| {c} | {statistics.median(v):,.0f} | {', '.join(f'{x:,.0f}' for x in v)} | {ratio} |")


if __name__ == "__main__":
    main()
