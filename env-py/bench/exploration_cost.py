"""What a fresh policy's exploration costs around its base controller (no training).

A residual agent starts at the zero action, i.e. at its base controller, but its training
episodes are the base plus the policy's exploration noise; when that noise alone costs more
than the agent could ever gain, the gradient is dominated by the noise. This script builds the
untrained PPO of each exploration setting of ``--settings`` (SB3's Gaussian noise, white at
every agent step, or its generalised state-dependent exploration, gSDE, which keeps the noise
a smooth function of the state within a rollout), rolls it out with the noise on as training
would, and prints the mean engagement cost J of the episodes beside the base's (the
deterministic zero action).

    python env-py/bench/exploration_cost.py --task upshift --base slip_control --episodes 64
"""

from __future__ import annotations

import argparse
import json

import numpy as np

#: name -> (PPO keyword arguments, policy keyword arguments): the settings compared.
SETTINGS = {
    "gauss-1.5": ({}, {"log_std_init": -1.5}),  # the shipped residual entry
    "gauss-3": ({}, {"log_std_init": -3.0}),
    "gauss-3.5": ({}, {"log_std_init": -3.5}),  # bench/hyperparams/ppo_quiet.yml
    "gauss-4": ({}, {"log_std_init": -4.0}),
    "gauss-5": ({}, {"log_std_init": -5.0}),  # bench/hyperparams/ppo_quiet_launch.yml
    "sde-3": ({"use_sde": True, "sde_sample_freq": -1}, {"log_std_init": -3.0}),
    "sde-4": ({"use_sde": True, "sde_sample_freq": -1}, {"log_std_init": -4.0}),
    "sde-5": ({"use_sde": True, "sde_sample_freq": -1}, {"log_std_init": -5.0}),
}


def env_options(task: str, base: str) -> dict:
    """The options of the study's residual-over-tuned runs (``study.py``): the shipped
    ``train --mode residual`` entry's options on ``task``, over ``base``'s tuned settings."""
    from clutch_env.train import load_hyperparams
    from clutch_env.tune import over_tuned

    options = dict(load_hyperparams("ppo", "residual")["env_options"])
    options.update(task=task, randomization="task", threads=1, **over_tuned(task, base))
    return options


def rollout_costs(model, venv, episodes: int, base: bool, sde: bool) -> np.ndarray:
    """Episode costs of ``episodes`` episodes of ``model`` with its noise (resampled per
    rollout with gSDE), or of the zero action (``base``)."""
    costs: list[float] = []
    obs = venv.reset()
    steps = 0
    while len(costs) < episodes:
        if sde and steps % model.n_steps == 0:
            model.policy.reset_noise(venv.num_envs)
        if base:
            action = np.zeros((venv.num_envs, 1), np.float32)
        else:
            action, _ = model.predict(obs, deterministic=False)
        obs, _, dones, infos = venv.step(action)
        steps += 1
        costs.extend(float(info["cost"]) for done, info in zip(dones, infos) if done)
    return np.asarray(costs[:episodes])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--task", default="upshift")
    p.add_argument("--base", default="slip_control")
    p.add_argument("--episodes", type=int, default=64)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--settings", nargs="+", default=list(SETTINGS), choices=sorted(SETTINGS))
    args = p.parse_args()

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from clutch_env.sb3 import ClutchVecEnv

    torch.set_num_threads(1)
    options = env_options(args.task, args.base)
    for name in ["base"] + args.settings:
        venv = VecNormalize(ClutchVecEnv(16, seed=args.seed, **options), gamma=0.995)
        kwargs, policy_kwargs = SETTINGS.get(name, ({}, {}))
        model = PPO("MlpPolicy", venv, seed=args.seed, n_steps=128, verbose=0, **kwargs,
                    policy_kwargs={"net_arch": [64, 64], **policy_kwargs})
        costs = rollout_costs(model, venv, args.episodes, name == "base", kwargs.get("use_sde", False))
        print(json.dumps({"setting": name, "mean_cost": float(costs.mean()),
                          "median_cost": float(np.median(costs)), "episodes": len(costs)}), flush=True)
        venv.close()


if __name__ == "__main__":
    main()
