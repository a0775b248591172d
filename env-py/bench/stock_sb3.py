"""Stock stable-baselines3 PPO on the registered tasks: what a first attempt learns.

``PPO("MlpPolicy", make_vec_env(task, n_envs))`` with every hyperparameter at SB3's default
(no normaliser, no tuned exploration), trained for a fixed step budget, then evaluated
deterministically on ``--eval-episodes`` episodes with held-out seeds: success rate, mean
return and the mean engagement cost ``J`` of every episode (failures charged; the final
info's ``cost``, docs/MODEL.md §3.5: the return is ``−J``), beside the zero action on the
same episodes (for the residual tasks: the backstepping controller).
A benchmark, not a test (BENCHMARKS.md records its output):

    python env-py/bench/stock_sb3.py                          # the default task, 300k steps
    python env-py/bench/stock_sb3.py --all --steps 300000     # every registered -v1 task
    python env-py/bench/stock_sb3.py --vehicle --seeds 0 1 2  # the -v2 vehicle ids, 3 seeds: a table
    python env-py/bench/stock_sb3.py --vehicle --version v1 --seeds 0 1 2   # the -v1 ids
    python env-py/bench/stock_sb3.py --env-id ClutchUpshift-v1 --env-options '{"residual_scale": 0.01}'
    python env-py/bench/stock_sb3.py --env-id ClutchUpshift-v1 --terms --ppo-kwargs '{"gamma": 1.0}'
    python env-py/bench/stock_sb3.py --vehicle --steps 0 --terms   # only what std-1 noise costs

``--terms`` prints each cost term's mean (``info["cost_*"]``) for stock PPO and the zero action,
and the zero action's J under SB3's initial exploration (Gaussian noise of std 1, clipped to
the action box): what a fresh policy's noise costs. ``--ppo-kwargs`` and ``--low-pass`` are
diagnostics, not stock settings: PPO arguments over SB3's defaults, and a first-order low-pass
filter (time constant in seconds) between the agent's action and the env, a wrapper of this
script only.

With several seeds it ends with a markdown table: per id, the zero action's mean J, stock
PPO's mean J per seed and the paired difference (episode by episode, the seeds' mean) with a
paired bootstrap 95 % interval (negative: stock PPO better than the zero action).
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import gymnasium as gym
import numpy as np
import stable_baselines3 as sb3
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env

import clutch_env


class LowPass(gym.ActionWrapper):
    """A first-order low-pass filter of time constant ``tau`` [s] on the action (a diagnostic:
    how much of stock PPO's loss is its white exploration noise). The filter starts at 0 at
    every reset; ``dt`` is the env's agent step [s]."""

    def __init__(self, env: gym.Env, tau: float, dt: float):
        super().__init__(env)
        self.alpha = float(1.0 - np.exp(-dt / tau))
        self.state = np.zeros(env.action_space.shape, np.float32)

    def reset(self, **kwargs):
        self.state[:] = 0.0
        return self.env.reset(**kwargs)

    def action(self, action):
        clipped = np.clip(action, self.action_space.low, self.action_space.high)
        self.state += self.alpha * (clipped - self.state)
        return self.state.copy()


def make(env_id: str, options: dict, low_pass: float) -> gym.Env:
    """``env_id`` with ``options``, behind the ``low_pass`` filter when it is positive."""
    env = gym.make(env_id, **options)
    if low_pass > 0:
        config = env.unwrapped.config
        env = LowPass(env, low_pass, config["control_period"] * config["action_repeat"])
    return env


def evaluate(act, env_id: str, episodes: int, seed: int, options: dict | None = None,
             low_pass: float = 0.0) -> dict[str, float]:
    """``act(obs) -> action`` over ``episodes`` episodes of ``env_id`` with ``options`` (seeds
    from ``seed``): success rate, mean return, mean J, every episode's J and each cost term's
    mean."""
    env = make(env_id, options or {}, low_pass)
    succ, costs, returns, terms = [], [], [], []
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        while True:
            obs, _, terminated, truncated, info = env.step(act(obs))
            if terminated or truncated:
                break
        succ.append(info["is_success"])
        returns.append(info["episode_return"])
        costs.append(info["cost"])
        terms.append({key: value for key, value in info.items() if key.startswith("cost_")})
    env.close()
    return {"success_rate": float(np.mean(succ)), "mean_return": float(np.mean(returns)),
            "mean_cost": float(np.mean(costs)), "costs": costs,
            "terms": {key: float(np.mean([t[key] for t in terms])) for key in terms[0]}}


class DeterministicPolicy:
    """``act(obs)`` of a trained model's deterministic policy: its Gaussian mean clipped to the
    action box (what ``model.predict(obs, deterministic=True)`` returns), counting on the way
    the steps whose mean lies outside the box and the largest |mean|. SB3 clips a sampled
    action to the box, so a mean past a bound also clips away most of the exploration noise."""

    def __init__(self, model):
        self.model = model
        self.low, self.high = model.action_space.low, model.action_space.high
        self.steps, self.outside, self.largest = 0, 0, 0.0

    def __call__(self, obs):
        with torch.no_grad():
            observation = self.model.policy.obs_to_tensor(obs)[0]
            mean = self.model.policy.get_distribution(observation).distribution.mean.cpu().numpy()[0]
        self.steps += 1
        self.outside += int(np.any((mean < self.low) | (mean > self.high)))
        self.largest = max(self.largest, float(np.max(np.abs(mean))))
        return np.clip(mean, self.low, self.high)


def print_terms(learnt: dict, zero: dict, noisy: dict) -> None:
    """Each cost term's mean: stock PPO, the zero action, their difference, the noisy zero action."""
    print(f"  {'term':24s} {'stock PPO':>10s} {'zero':>8s} {'difference':>10s} {'zero + noise':>12s}")
    for key in zero["terms"]:
        a, b, c = learnt["terms"][key], zero["terms"][key], noisy["terms"][key]
        print(f"  {key:24s} {a:10.4f} {b:8.4f} {a - b:+10.4f} {c:12.4f}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--env-id", default=clutch_env.ENV_ID, help="registered task")
    p.add_argument("--all", action="store_true", help="every training task of clutch_env.TASKS")
    p.add_argument("--steps", type=int, default=300_000, help="training budget (env steps; 0: no training, only the zero action)")
    p.add_argument("--n-envs", type=int, default=4)
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    p.add_argument("--vehicle", action="store_true", help="the vehicle ids of --version (ClutchUpshift-v2, ...)")
    p.add_argument("--version", default="v2", choices=("v1", "v2"),
                   help="the version of the vehicle ids of --vehicle (v1: 0.05 A per unit over ±1; v2: 5 mA over ±10)")
    p.add_argument("--eval-episodes", type=int, default=100)
    p.add_argument("--torch-threads", type=int, default=1)
    p.add_argument("--env-options", type=json.loads, default={}, metavar="JSON",
                   help='options of the ids, e.g. \'{"residual_scale": 0.01}\'')
    p.add_argument("--ppo-kwargs", type=json.loads, default={}, metavar="JSON",
                   help='diagnostic: PPO arguments over SB3\'s defaults, e.g. \'{"gamma": 1.0}\'')
    p.add_argument("--low-pass", type=float, default=0.0, metavar="SECONDS",
                   help="diagnostic: a first-order low-pass filter of the action (0: none)")
    p.add_argument("--terms", action="store_true",
                   help="print each cost term, and the zero action under std-1 exploration noise")
    args = p.parse_args()
    torch.set_num_threads(args.torch_threads)
    ids = [i for i in clutch_env.TASKS if i.endswith("-v1")] if args.all else [args.env_id]
    if args.vehicle:
        ids = [i for i in clutch_env.TASKS if i.endswith(f"-{args.version}") and clutch_env.TASKS[i].get("task")]
    print(f"clutch_env {clutch_env.__version__}, SB3 {sb3.__version__}, torch {torch.__version__}, "
          f"Python {platform.python_version()}, {platform.machine()}; PPO('MlpPolicy') with SB3 defaults, "
          f"n_envs {args.n_envs}, seeds {args.seeds}, {args.steps} steps, options {args.env_options}, PPO arguments "
          f"{args.ppo_kwargs}, low-pass {args.low_pass} s; evaluation: "
          f"{args.eval_episodes} deterministic episodes, seeds 10000+")
    table = []
    for env_id in ids:
        zero = evaluate(lambda o: np.zeros(1, np.float32), env_id, args.eval_episodes, 10_000, args.env_options,
                        args.low_pass)
        if args.terms:
            rng = np.random.default_rng(0)
            box_env = make(env_id, args.env_options, args.low_pass)
            box = box_env.action_space
            box_env.close()
            noisy = evaluate(lambda o: np.clip(rng.normal(size=1), box.low, box.high).astype(np.float32), env_id,
                             args.eval_episodes, 10_000, args.env_options, args.low_pass)
        if args.steps == 0:
            # No training: what the noise of a fresh policy costs, beside the zero action.
            print(f"{env_id}: zero action J {zero['mean_cost']:.3f}"
                  + (f", zero action + std-1 noise J {noisy['mean_cost']:.3f}" if args.terms else ""), flush=True)
            continue
        learnt_costs = []
        for seed in args.seeds:
            venv = make_vec_env(lambda: make(env_id, args.env_options, args.low_pass), n_envs=args.n_envs, seed=seed)
            model = PPO("MlpPolicy", venv, seed=seed, verbose=0, **args.ppo_kwargs)
            start = time.time()
            model.learn(total_timesteps=args.steps)
            wall = time.time() - start
            policy = DeterministicPolicy(model)
            learnt = evaluate(policy, env_id, args.eval_episodes, 10_000, args.env_options, args.low_pass)
            learnt_costs.append(learnt["costs"])
            print(f"{env_id} seed {seed}: trained {model.num_timesteps} steps in {wall:.0f} s", flush=True)
            for name, r in (("stock PPO", learnt), ("zero action", zero)):
                print(f"  {name:11s}: success {100 * r['success_rate']:.1f} %, mean return {r['mean_return']:.3f}, "
                      f"mean cost J {r['mean_cost']:.3f}", flush=True)
            if args.terms:
                std = float(torch.exp(model.policy.log_std.detach()).mean())
                print(f"  the policy's exploration std at the end: {std:.3f}; its mean outside the action box "
                      f"on {100 * policy.outside / policy.steps:.1f} % of the steps (largest |mean| "
                      f"{policy.largest:.2f}); zero action + std-1 "
                      f"noise: J {noisy['mean_cost']:.3f}")
                print_terms(learnt, zero, noisy)
            venv.close()
        table.append((env_id, zero, learnt_costs))
    if len(args.seeds) > 1 and args.steps > 0:
        from clutch_env import stats

        print(f"\n| id | zero action J | stock PPO J per seed | ΔJ (seeds' mean − zero) [95 % CI] |")
        print("|---|---:|---|---|")
        for env_id, zero, learnt_costs in table:
            mean_over_seeds = np.mean(np.array(learnt_costs), axis=0)
            diff = stats.paired_difference(mean_over_seeds, zero["costs"], seed=0)
            per_seed = ", ".join(f"{np.mean(c):.3f}" for c in learnt_costs)
            print(f"| {env_id} | {zero['mean_cost']:.3f} | {per_seed} | {diff} |")


if __name__ == "__main__":
    main()
