"""Does a policy's exploration noise hide what its deterministic policy costs?

Scores each run's deterministic policy and the same policy with Gaussian noise added to its
mean action (white, or held over ``--hold`` agent steps as sbx's ``sde_sample_freq`` holds it),
against the base controller (the zero residual) with the same noise draws, on a task's
validation draw (its nominal plant and ``--plants`` plants of seed 4242, as ``train
--validate-every``). Paired per plant (the noise draws are common to base and policy), averaged
over ``--noise-seeds`` draws; the interval is 1.96 standard errors over the plants.

    .venv/bin/python env-py/bench/noise_masking.py --task upshift RUN [RUN ...] \
        --noise 0:1 0.0145:16 0.0183:16 0.03:1
"""

from __future__ import annotations

import argparse

import numpy as np

from clutch_env import evaluate
from clutch_env.train import VALIDATION_SEED


def episode_costs(policy: evaluate.Policy, scenarios: list, task: str, std: float, hold: int, seed: int,
                  zero: bool = False) -> np.ndarray:
    """J of one episode per scenario: the policy's action (0 with ``zero``) plus noise of
    standard deviation ``std`` [units of action], a new draw every ``hold`` steps."""
    env = policy.make_env([s["params"] for s in scenarios], task)
    obs = env.reset()
    n = len(scenarios)
    rng = np.random.default_rng(seed)
    total, ended = np.zeros(n), np.zeros(n, bool)
    low, high = env.action_space.low, env.action_space.high
    eps = np.zeros((n,) + env.action_space.shape)
    step = 0
    while not ended.all():
        action = np.zeros_like(eps) if zero else policy.act(obs)
        if std > 0:
            if step % hold == 0:
                eps = rng.standard_normal(eps.shape)
            action = np.clip(action + std * eps, low, high)
        obs, reward, done, _ = env.step(action.astype(np.float32))
        total += np.where(ended, 0.0, reward)  # an ended env's next episode is not counted
        ended |= done
        step += 1
    env.close()
    return -total


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("runs", nargs="+", help="run directories (or selected runs) of one task")
    p.add_argument("--task", required=True)
    p.add_argument("--plants", type=int, default=64)
    p.add_argument("--noise-seeds", type=int, default=8)
    p.add_argument("--noise", nargs="+", default=["0:1", "0.0145:16", "0.03:1"],
                   help="STD:HOLD pairs (std in units of action; 0 = deterministic)")
    args = p.parse_args()
    if not 1 <= args.plants <= 1000 or not 1 <= args.noise_seeds <= 100:
        raise SystemExit("--plants must be within 1..1000, --noise-seeds within 1..100")
    scenarios = evaluate.task_scenarios(args.task, args.plants, VALIDATION_SEED)
    print(f"{args.task}: nominal plant + {args.plants} plants of seed {VALIDATION_SEED}; mean J, "
          "and the policy's paired difference to the base under the same noise [± 1.96 SE over plants]")
    noises = []
    for pair in args.noise:
        std_text, _, hold_text = pair.partition(":")
        std, hold = float(std_text), int(hold_text or 1)
        if not (np.isfinite(std) and std >= 0 and hold >= 1):
            raise SystemExit(f"--noise {pair}: STD >= 0 and HOLD >= 1")
        noises.append((std, hold))
    # Each run's model loaded once; the first run's env (the zero action in it) is the base.
    policies = [evaluate.Policy(run, args.task) for run in args.runs]
    for std, hold in noises:
        draws = range(args.noise_seeds if std > 0 else 1)
        base = np.mean([episode_costs(policies[0], scenarios, args.task, std, hold, s, zero=True) for s in draws], axis=0)
        line = f"| std {std:g}, hold {hold} | base {base.mean():.4f} |"
        for policy in policies:
            j = np.mean([episode_costs(policy, scenarios, args.task, std, hold, s) for s in draws], axis=0)
            d = j - base
            line += f" {j.mean():.4f} ({d.mean():+.4f} ± {1.96 * d.std(ddof=1) / np.sqrt(len(d)):.4f}) |"
        print(line, flush=True)


if __name__ == "__main__":
    main()
