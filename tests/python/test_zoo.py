"""The real RL Zoo (issue #14): ``rl_zoo3.train`` trains on a registered task with the shipped
hyperparameters (``clutch_env/hyperparams/{ppo,sac}.yml``, the zoo's own format) and
``rl_zoo3.enjoy`` replays the result: the commands of docs/ecosystem.md, as written there,
with a tiny budget appended (512 steps on 2 envs; the zoo takes the last value of a flag)."""

import os
import re
import shlex
import subprocess
import sys

import pytest
import yaml

import clutch_env
from clutch_env import hyperparams
from clutch_env.train import load_hyperparams

pytest.importorskip("rl_zoo3")

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def page_commands(prefix):
    """The shell commands of docs/ecosystem.md that start with ``prefix``."""
    text = open(os.path.join(ROOT, "docs", "ecosystem.md")).read()
    blocks = re.findall(r"^```sh\n(.*?)^```", text, re.S | re.M)
    return [shlex.split(line) for b in blocks for line in b.splitlines() if line.startswith(prefix)]

ALGOS = ("ppo", "sac")
ZOO_KEYS = set(hyperparams.ZOO_KEYS) | {"policy_kwargs"}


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


def _run(args, cwd):
    assert args[:2] == ["python", "-m"]
    out = subprocess.run([sys.executable, *args[1:]], cwd=cwd, capture_output=True, text=True,
                         timeout=600, env=dict(os.environ, MPLBACKEND="Agg"))
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-3000:]
    return out.stdout


def test_zoo_trains_and_enjoy_replays(tmp_path):
    (train,) = page_commands("python -m rl_zoo3.train")
    (enjoy,) = page_commands("python -m rl_zoo3.enjoy")
    env_id = train[train.index("--env") + 1]
    assert env_id == clutch_env.ENV_ID and enjoy[enjoy.index("--env") + 1] == env_id
    _run(train + ["-n", "1024", "--eval-freq", "-1", "-f", "logs", "--seed", "1",
                  "--hyperparams", "n_envs:2", "n_steps:128", "batch_size:128"], cwd=tmp_path)
    run = tmp_path / "logs" / "ppo" / f"{env_id}_1"
    assert (run / f"{env_id}.zip").exists() and (run / env_id / "vecnormalize.pkl").exists()
    saved = dict(yaml.unsafe_load((run / env_id / "config.yml").read_text()))
    shipped = hyperparams.load("ppo")[env_id]
    assert saved["policy_kwargs"] == shipped["policy_kwargs"] and saved["gamma"] == shipped["gamma"]
    # Monitor files of the zoo: the episodes of the registered task (300 agent steps at most;
    # 512 steps per env, so that even an episode that runs to the time limit is recorded).
    lengths = [int(line.split(",")[1]) for line in (run / "0.monitor.csv").read_text().splitlines()[2:]]
    assert lengths and max(lengths) <= 300
    out = _run(enjoy + ["-n", "400"], cwd=tmp_path)
    assert "Loading running average" in out  # the run's VecNormalize statistics
    assert "Success rate:" in out and "Episode Reward" in out
