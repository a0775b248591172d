"""A second maintained library on a registered id: skrl's PPO on ``ClutchUpshift-v1``.

Issue 33, point 5: "any maintained library trains on it". skrl (torch, CPU, one torch thread)
trains its own PPO agent through its own Gymnasium wrapper on the native vector env of the
registered id (``gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")``),
with skrl's standard preprocessors (``RunningStandardScaler`` of the observations and of the
value targets) and a small Gaussian policy and value MLP, for ``--steps`` agent steps per seed.
Each trained policy is then evaluated deterministically (its mean action) on ``--eval-episodes``
episodes of ``gym.make(id)`` with seeds 10000+, beside the zero action (on ``-v1``: the tuned
slip controller alone) on the same episodes; the score is the final info's ``cost``, the
engagement cost J (lower is better). It records whether any NaN (or infinity) appeared in the
actions, the losses or the parameters. A benchmark, not a test (BENCHMARKS.md records its output):

    python env-py/bench/second_library.py                        # 3 seeds, 6e5 steps each
    python env-py/bench/second_library.py --seeds 0 --steps 50000
    python env-py/bench/second_library.py --preset naive         # the settings that diverged
    python env-py/bench/second_library.py --env-options '{"observation_scale": "bounds", "credit": "running"}' \
        --override observation_key=None                          # O(1) observations, no normaliser

It ends with a markdown table: per seed, NaN yes/no, the policy's mean J, the zero action's mean
J, the paired ΔJ (policy − zero, episode by episode) with a paired bootstrap 95 % interval
(``clutch_env.stats.paired_difference``; negative: skrl's policy better) and the wall time.

The settings (``--preset fixed``, the default), all documented skrl options (the env is used
as registered, with its documented ``autoreset_mode`` option), and why:

- A mean inside the action space: ``tanh`` scaled to the bounds, as skrl's Pendulum examples do.
  This is the fix for the NaN. skrl's ``GaussianMixin(clip_actions=True)`` clips the sampled
  action and then takes its log-probability at the clipped value; an unbounded (linear) mean
  that drifts outside the range (it reached 2.5 on ``ClutchUpshift-v0``) puts the clipped
  actions 40 standard deviations into the tail (log-probabilities down to −1.3·10³), a small
  change of the mean moves them by ~100, ``exp(log π − log π_old)`` overflows float32, the
  gradient norm is infinite (the 0.5 norm clip cannot clip it) and one minibatch turns every
  parameter into NaN. Measured with ``--preset naive --env-id ClutchUpshift-v0``: seed 1 goes
  NaN at step 8591 (it is deterministic) while its standard deviation stays at 0.025-0.032,
  so the log-std did not collapse; with the mean bounded (``--override bounded_mean=True``,
  nothing else changed) 0 of 3 seeds go NaN. With the mean inside the range, a clipped action
  is never further from the mean than the sample was, so its log-probability stays bounded.
- ``observation_preprocessor=RunningStandardScaler``. skrl 2.x tells the environment's
  observations (``inputs["observations"]``, ``observation_preprocessor``) from the critic's
  privileged states (``inputs["states"]``, ``state_preprocessor``); a Gymnasium vector env has
  no states, so a 1.x-style ``state_preprocessor`` standardises nothing and the networks see
  the raw observation (the clamp pressure reaches 45 bar), which makes large jumps of the mean
  likely (alone, it also avoided the NaN in 3 of 3 seeds of the naive preset on v0).
- ``autoreset_mode=SAME_STEP``. skrl's Gymnasium wrapper takes each step's observation as the
  next state, the Gymnasium 1.x convention of ``SAME_STEP``; with the vector env's default
  ``NEXT_STEP`` every episode end adds a transition whose action was ignored (reward 0, no
  termination) that bootstraps the end of an episode from the start of the next one.
- A quiet, bounded log-std: initial −3 (std 0.05: 2.5 mA of coil current at 0.05 A per unit
  action), ``min_log_std`` −5 (``GaussianMixin``; skrl's default floor is −20). The cost is
  steep and one-sided around the base: on the 50 evaluation plants a constant residual of
  −0.2 raises the mean J by 0.51, +0.2 by 0.008, so the noise itself is costly and biases the
  mean; starts at −1.5 and −2.5 gave the same no-NaN result with more seed-to-seed spread.
- ``KLAdaptiveLR`` (kl_threshold 0.008, as skrl's examples) from 3·10⁻⁴ with ``max_lr`` 10⁻³
  (its default cap of 10⁻² is reached within the first updates here), and ``kl_threshold``
  early stopping at 0.05; ``grad_norm_clip`` 0.5, ``ratio_clip`` 0.2 and ``value_clip`` 0.2
  (skrl's defaults; the value clip acts on the standardised values).
- ``discount_factor`` 1: J is undiscounted and an episode is finite (the time is observed);
  see env-py/bench/hyperparams/fast_ppo.yml for the measurement behind it.

``--preset naive`` is skrl's ``PPO_CFG`` defaults with a linear mean, the 1.x-style
``state_preprocessor``, ``NEXT_STEP`` and the SB3 study's initial log-std of −3.5;
``--override KEY=VALUE`` changes one entry of a preset (e.g. ``--override bounded_mean=True``).
The settings were chosen with probes on this same evaluation draw (1-3 seeds each), so the
table's ΔJ is not a held-out estimate; at 2·10⁵ steps the policies stay within a few
hundredths of the base, in both directions, whatever the settings.
"""

from __future__ import annotations

import argparse
import ast
import json
import math
import platform
import tempfile
import time

import gymnasium as gym
import numpy as np
import skrl
import torch
import torch.nn as nn
from gymnasium.vector import AutoresetMode
from skrl.agents.torch import ExperimentCfg
from skrl.agents.torch.ppo import PPO, PPO_CFG
from skrl.envs.wrappers.torch import wrap_env
from skrl.memories.torch import RandomMemory
from skrl.models.torch import DeterministicMixin, GaussianMixin, Model
from skrl.resources.preprocessors.torch import RunningStandardScaler
from skrl.resources.schedulers.torch import KLAdaptiveLR
from skrl.trainers.torch import SequentialTrainer
from skrl.utils import set_seed

import clutch_env
import stock_sb3  # env-py/bench/stock_sb3.py, beside this script: its evaluation loop
from clutch_env import stats

ENV_ID = "ClutchUpshift-v1"
EVAL_SEED = 10_000

# The two presets (see the module's docstring): "fixed" trains; "naive" diverged (issue 33).
PRESETS = {
    "fixed": dict(observation_key="observation_preprocessor", autoreset=AutoresetMode.SAME_STEP,
                  bounded_mean=True, log_std_init=-3.0, min_log_std=-5.0, max_log_std=0.5, learning_rate=3e-4,
                  kl_adaptive=True, max_lr=1e-3, kl_threshold=0.05, rollouts=128, epochs=5, mini_batches=4,
                  value_loss_scale=1.0, gamma=1.0),
    # skrl's PPO_CFG defaults but for the 1.x-style preprocessor and the quiet start
    "naive": dict(observation_key="state_preprocessor", autoreset=AutoresetMode.NEXT_STEP,
                  bounded_mean=False, log_std_init=-3.5, min_log_std=-20.0, max_log_std=2.0, learning_rate=1e-3,
                  kl_adaptive=False, max_lr=None, kl_threshold=0.0, rollouts=16, epochs=8, mini_batches=2,
                  value_loss_scale=2.5, gamma=0.99),
}


def mlp(inputs: int, outputs: int, hidden: int, out_gain: float) -> nn.Sequential:
    """Two tanh hidden layers, orthogonal weights, a small last layer (the output starts near 0)."""
    net = nn.Sequential(nn.Linear(inputs, hidden), nn.Tanh(), nn.Linear(hidden, hidden), nn.Tanh(),
                        nn.Linear(hidden, outputs))
    for layer, gain in zip(net[::2], (math.sqrt(2), math.sqrt(2), out_gain)):
        nn.init.orthogonal_(layer.weight, gain)
        nn.init.zeros_(layer.bias)
    return net


class Policy(GaussianMixin, Model):
    """Gaussian policy: an MLP mean (``bounded_mean``: tanh-squashed into the action space, as in
    skrl's Pendulum examples) and a state-independent log-std parameter; sampled actions are
    clipped to the action space (``clip_actions``)."""

    def __init__(self, observation_space, action_space, device, *, hidden, log_std_init, min_log_std,
                 max_log_std, bounded_mean):
        Model.__init__(self, observation_space=observation_space, action_space=action_space, device=device)
        GaussianMixin.__init__(self, clip_actions=True, clip_log_std=True, min_log_std=min_log_std,
                               max_log_std=max_log_std, reduction="sum")
        self.net = mlp(self.num_observations, self.num_actions, hidden, 0.01)
        self.log_std_parameter = nn.Parameter(torch.full((self.num_actions,), float(log_std_init)))
        self.bounded_mean = bounded_mean
        low, high = (torch.as_tensor(b, dtype=torch.float32, device=self.device)
                     for b in (action_space.low, action_space.high))
        self.register_buffer("centre", (high + low) / 2)
        self.register_buffer("half_range", (high - low) / 2)

    def compute(self, inputs, role=""):
        mean = self.net(inputs["observations"])
        if self.bounded_mean:
            mean = self.centre + self.half_range * torch.tanh(mean)
        return mean, {"log_std": self.log_std_parameter}


class Value(DeterministicMixin, Model):
    """State-value MLP."""

    def __init__(self, observation_space, action_space, device, *, hidden):
        Model.__init__(self, observation_space=observation_space, action_space=action_space, device=device)
        DeterministicMixin.__init__(self, clip_actions=False)
        self.net = mlp(self.num_observations, 1, hidden, 1.0)

    def compute(self, inputs, role=""):
        return self.net(inputs["observations"]), {}


class WatchedPPO(PPO):
    """skrl's PPO, unchanged, noting the first non-finite action or tracked loss it meets."""

    nan_at: str | None = None

    def _note(self, what: str, value) -> None:
        if self.nan_at is None and not bool(torch.isfinite(torch.as_tensor(value)).all()):
            self.nan_at = what

    def act(self, observations, states, *, timestep, timesteps):
        actions, outputs = super().act(observations, states, timestep=timestep, timesteps=timesteps)
        self._note(f"action at step {timestep}", actions)
        return actions, outputs

    def track_data(self, tag, value):
        if tag.startswith("Loss") or tag.startswith("Policy"):
            self._note(f"{tag} at step {self._step}", value)
        if tag == "Policy / Standard deviation" and math.isfinite(value):
            self.std_range = (min(self.std_range[0], value), max(self.std_range[1], value))
        if tag == "Learning / Learning rate":
            self.lr_range = (min(self.lr_range[0], value), max(self.lr_range[1], value))
        super().track_data(tag, value)

    std_range = lr_range = (math.inf, -math.inf)

    def post_interaction(self, *, timestep, timesteps):
        self._step = timestep
        super().post_interaction(timestep=timestep, timesteps=timesteps)

    _step = 0


def make_agent(env, args, preset: dict) -> WatchedPPO:
    """skrl's PPO over ``env`` (a skrl wrapper) with the preset's settings."""
    obs_space, act_space, device = env.observation_space, env.action_space, env.device
    models = {
        "policy": Policy(obs_space, act_space, device, hidden=args.hidden, log_std_init=preset["log_std_init"],
                         min_log_std=preset["min_log_std"], max_log_std=preset["max_log_std"],
                         bounded_mean=preset["bounded_mean"]),
        "value": Value(obs_space, act_space, device, hidden=args.hidden),
    }
    scaler = {"observation_preprocessor": None, "state_preprocessor": None}
    if preset["observation_key"] is not None:  # None: the raw observation (observation_scale="bounds")
        scaler[preset["observation_key"]] = RunningStandardScaler
    cfg = PPO_CFG(
        rollouts=preset["rollouts"],
        learning_epochs=preset["epochs"],
        mini_batches=preset["mini_batches"],
        discount_factor=preset["gamma"],
        gae_lambda=0.95,
        learning_rate=preset["learning_rate"],
        learning_rate_scheduler=KLAdaptiveLR if preset["kl_adaptive"] else None,
        learning_rate_scheduler_kwargs={"kl_threshold": 0.008, "max_lr": preset["max_lr"]}
        if preset["kl_adaptive"] else {},
        kl_threshold=preset["kl_threshold"],
        grad_norm_clip=0.5,
        ratio_clip=0.2,
        value_clip=0.2,
        value_loss_scale=preset["value_loss_scale"],
        entropy_loss_scale=0.0,
        observation_preprocessor=scaler["observation_preprocessor"],
        observation_preprocessor_kwargs={"size": obs_space, "device": device},
        state_preprocessor=scaler["state_preprocessor"],
        state_preprocessor_kwargs={"size": obs_space, "device": device},
        value_preprocessor=RunningStandardScaler,
        value_preprocessor_kwargs={"size": 1, "device": device},
        experiment=ExperimentCfg(directory=args.log_dir, write_interval=0, checkpoint_interval=0),
    )
    memory = RandomMemory(memory_size=preset["rollouts"], num_envs=env.num_envs, device=device)
    return WatchedPPO(models=models, memory=memory, observation_space=obs_space, action_space=act_space,
                      device=device, cfg=cfg)


def finite_parameters(agent: PPO) -> bool:
    return all(bool(torch.isfinite(p).all()) for m in (agent.policy, agent.value) for p in m.parameters())


def evaluate(env_id: str, act, episodes: int, options: dict | None = None) -> np.ndarray:
    """J (the final info's ``cost``) of ``act(obs) -> action`` on episodes seeded 10000+ (the
    episode loop of the stock SB3 benchmark, same seeds) of ``env_id`` with ``options``."""
    costs = stock_sb3.evaluate(act, env_id, episodes, EVAL_SEED, options)["costs"]
    return np.asarray(costs, dtype=np.float64)


def mean_action(agent: PPO, low: np.ndarray, high: np.ndarray):
    """The trained policy's deterministic action (its mean, in the action space)."""
    def act(obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            _, outputs = agent.act(torch.as_tensor(obs, dtype=torch.float32).view(1, -1), None,
                                   timestep=0, timesteps=0)
        mean = outputs["mean_actions"].cpu().numpy().reshape(-1)
        return np.clip(mean, low, high).astype(np.float32)
    return act


def span(values: tuple[float, float], constant: float) -> str:
    """``low..high`` of a tracked quantity, or the constant when it was never tracked."""
    return f"{constant:.2g} (constant)" if values[0] > values[1] else f"{values[0]:.2g}..{values[1]:.2g}"


def train_one(seed: int, args, preset: dict) -> dict:
    set_seed(seed)
    venv = gym.make_vec(args.env_id, num_envs=args.n_envs, vectorization_mode="vector_entry_point",
                        autoreset_mode=preset["autoreset"], threads=args.env_threads, **args.env_options)
    env = wrap_env(venv, wrapper="gymnasium", verbose=False)
    agent = make_agent(env, args, preset)
    trainer = SequentialTrainer(env=env, agents=agent, cfg={
        "timesteps": args.steps // args.n_envs, "headless": True, "disable_progressbar": True,
        "close_environment_at_exit": False})
    start = time.time()
    error = None
    try:
        trainer.train()
    except clutch_env.InvalidInputError as e:  # the env refuses NaN actions
        error = str(e).splitlines()[0]
        agent.nan_at = agent.nan_at or f"the env refused an action: {error}"
    wall = time.time() - start
    env.close()
    if not finite_parameters(agent):
        agent.nan_at = agent.nan_at or "parameters after training"
    space = venv.single_action_space
    agent.enable_training_mode(False)
    costs = None  # a policy with NaN parameters has no J (the env refuses its actions)
    if finite_parameters(agent):
        costs = evaluate(args.env_id, mean_action(agent, space.low, space.high), args.eval_episodes,
                         args.env_options)
    return {"seed": seed, "nan": agent.nan_at, "costs": costs, "wall": wall, "std": agent.std_range, "lr": agent.lr_range,
            "steps": (args.steps // args.n_envs) * args.n_envs}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--steps", type=int, default=600_000, help="training budget per seed (agent steps)")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--preset", choices=sorted(PRESETS), default="fixed",
                   help="'fixed': the settings of the docstring; 'naive': those that diverged")
    p.add_argument("--n-envs", type=int, default=16)
    p.add_argument("--env-id", default=ENV_ID, help="registered vehicle id (the zero action is its base)")
    p.add_argument("--override", nargs="*", default=[], metavar="KEY=VALUE",
                   help="replace entries of the preset, e.g. min_log_std=-20 (Python literals)")
    p.add_argument("--env-options", type=json.loads, default={}, metavar="JSON",
                   help='options of the id, e.g. \'{"observation_scale": "bounds"}\' (with --override observation_key=None: no normaliser)')
    p.add_argument("--hidden", type=int, default=64, help="width of the two hidden layers")
    p.add_argument("--eval-episodes", type=int, default=50)
    p.add_argument("--env-threads", type=int, default=1, help="Rust workers of the vector env")
    p.add_argument("--torch-threads", type=int, default=1)
    args = p.parse_args()
    torch.set_num_threads(args.torch_threads)
    preset = dict(PRESETS[args.preset])
    for item in args.override:
        key, _, value = item.partition("=")
        if key not in preset:
            p.error(f"--override {item}: the preset has no {key!r} (it has {', '.join(preset)})")
        preset[key] = AutoresetMode[value] if key == "autoreset" else ast.literal_eval(value)
    skrl.logger.setLevel("WARNING")
    print(f"clutch_env {clutch_env.__version__}, skrl {skrl.__version__}, torch {torch.__version__}, "
          f"gymnasium {gym.__version__}, Python {platform.python_version()}, {platform.machine()}, "
          f"{torch.get_num_threads()} torch thread(s); {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    shown = {k: getattr(v, "name", v) for k, v in preset.items()}
    print(f"skrl PPO on {args.env_id} {args.env_options or ''} (native vector env, {args.n_envs} envs), preset {args.preset} {shown}, "
          f"MLP {args.hidden}x2; {args.steps} steps per seed; evaluation: "
          f"{args.eval_episodes} deterministic episodes, seeds {EVAL_SEED}+", flush=True)
    zero = evaluate(args.env_id, lambda o: np.zeros(1, np.float32), args.eval_episodes, args.env_options)
    rows = []
    with tempfile.TemporaryDirectory() as log_dir:
        args.log_dir = log_dir
        for seed in args.seeds:
            r = train_one(seed, args, preset)
            rows.append(r)
            j = "none (NaN parameters)" if r["costs"] is None else f"{r['costs'].mean():.4f}"
            print(f"seed {seed}: {r['steps']} steps in {r['wall']:.0f} s, NaN: {r['nan'] or 'none'}, "
                  f"policy std over the updates {r['std'][0]:.3g}..{r['std'][1]:.3g}, learning rate "
                  f"{span(r['lr'], preset['learning_rate'])}, J {j} "
                  f"(zero action {zero.mean():.4f})", flush=True)
    print("\n| seed | NaN | skrl PPO J | zero-action J | ΔJ (PPO − zero) [95 % CI] | wall time |")
    print("|---:|---|---:|---:|---|---:|")
    for r in rows:
        if r["costs"] is None:
            j, diff = "—", "—"
        else:
            j, diff = f"{r['costs'].mean():.4f}", stats.paired_difference(r["costs"], zero, seed=0)
        print(f"| {r['seed']} | {'yes' if r['nan'] else 'no'} | {j} | {zero.mean():.4f} | {diff} | "
              f"{r['wall']:.0f} s |")


if __name__ == "__main__":
    main()
