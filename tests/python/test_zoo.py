"""The real RL Zoo (issue #14): ``rl_zoo3.train`` trains on a registered task with the shipped
hyperparameters (``clutch_env/hyperparams/{ppo,sac}.yml``, the zoo's own format) and
``rl_zoo3.enjoy`` replays the result. Tiny budget: 512 steps on 2 envs."""

import os
import subprocess
import sys

import pytest
import yaml

import clutch_env
from clutch_env import hyperparams
from clutch_env.train import load_hyperparams

pytest.importorskip("rl_zoo3")

ALGOS = ("ppo", "sac")
#: The keys the zoo itself reads from an entry (the rest go to the algorithm's constructor).
ZOO_KEYS = {"n_envs", "n_timesteps", "policy", "normalize", "policy_kwargs", "env_kwargs"}


@pytest.mark.parametrize("algo", ALGOS)
def test_shipped_files_are_in_the_zoo_format(algo):
    import stable_baselines3 as sb3

    table = hyperparams.load(algo)
    assert getattr(__import__(f"clutch_env.hyperparams.{algo}", fromlist=["x"]), "hyperparams") == table
    tasks = [t for t, options in clutch_env.TASKS.items() if options]  # not the paper-faithful ids
    for env_id in tasks:
        entry = table[env_id]
        assert isinstance(entry["policy_kwargs"], str) and entry["policy_kwargs"].startswith("dict(")
        assert {"n_envs", "n_timesteps", "policy", "normalize"} <= set(entry)
        algo_args = set(entry) - ZOO_KEYS
        cls = {"ppo": sb3.PPO, "sac": sb3.SAC}[algo]
        assert algo_args <= set(cls.__init__.__code__.co_varnames), algo_args
    # The entries of `python -m clutch_env train --mode`: the same hyperparameters, with the
    # options of the ids the zoo trains on.
    for mode, env_id in (("residual", clutch_env.ENV_ID), ("direct", "ClutchEngagementDirect-v1")):
        entry = load_hyperparams(algo, mode)
        assert entry.pop("env_options") == clutch_env.TASKS[env_id]
        assert entry == table[env_id]


def _run(module, *args, cwd):
    out = subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, capture_output=True, text=True,
                         timeout=600, env=dict(os.environ, MPLBACKEND="Agg"))
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-3000:]
    return out.stdout


def test_zoo_trains_and_enjoy_replays(tmp_path):
    env_id = clutch_env.ENV_ID
    _run("rl_zoo3.train", "--algo", "ppo", "--env", env_id, "--gym-packages", "clutch_env",
         "--conf-file", "clutch_env.hyperparams.ppo", "-n", "512", "--eval-freq", "-1", "-f", "logs",
         "--seed", "1", "--hyperparams", "n_envs:2", "n_steps:128", "batch_size:128", cwd=tmp_path)
    run = tmp_path / "logs" / "ppo" / f"{env_id}_1"
    assert (run / f"{env_id}.zip").exists() and (run / env_id / "vecnormalize.pkl").exists()
    saved = dict(yaml.unsafe_load((run / env_id / "config.yml").read_text()))
    shipped = hyperparams.load("ppo")[env_id]
    assert saved["policy_kwargs"] == shipped["policy_kwargs"] and saved["gamma"] == shipped["gamma"]
    # Monitor files of the zoo: the episodes of the registered task (300 agent steps at most).
    lengths = [int(line.split(",")[1]) for line in (run / "0.monitor.csv").read_text().splitlines()[2:]]
    assert lengths and max(lengths) <= 300
    out = _run("rl_zoo3.enjoy", "--algo", "ppo", "--env", env_id, "--gym-packages", "clutch_env",
               "-f", "logs", "--exp-id", "1", "-n", "400", "--no-render", "--deterministic", cwd=tmp_path)
    assert "Loading running average" in out  # the run's VecNormalize statistics
    assert "Success rate:" in out and "Episode Reward" in out
