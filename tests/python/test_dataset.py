"""Offline data (issue #14): ``python -m clutch_env dataset`` writes a Minari dataset of
engagements that ``minari.load_dataset`` loads, and what it holds is what the env returns
(replayed from each episode's seed and stored actions)."""

import os
import re
import shlex
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import clutch_env

minari = pytest.importorskip("minari")
pytest.importorskip("h5py")

DIRECT = "ClutchEngagementDirect-v1"
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PAGE = open(os.path.join(ROOT, "docs", "ecosystem.md")).read()


def _load(root, dataset_id, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    return minari.load_dataset(dataset_id)


def _replay(dataset, episode, metadata):
    """The env of the dataset, reset with the episode's seed and stepped with its actions."""
    env = dataset.recover_environment()
    obs, _ = env.reset(seed=metadata["seed"])
    assert np.array_equal(obs, episode.observations[0])
    for t, action in enumerate(episode.actions):
        obs, reward, terminated, truncated, info = env.step(action)
        assert np.array_equal(obs, episode.observations[t + 1]), t
        assert reward == pytest.approx(episode.rewards[t], rel=1e-12, abs=1e-12)
        assert (terminated, truncated) == (episode.terminations[t], episode.truncations[t])
        assert info["jerk"] == pytest.approx(episode.infos["jerk"][t + 1], rel=1e-12)
    assert terminated or truncated
    return info


def test_cli_writes_a_dataset_that_minari_loads(tmp_path, monkeypatch):
    out = subprocess.run([sys.executable, "-m", "clutch_env", "dataset", "--policy", "backstepping",
                          "--episodes", "3", "--env-id", DIRECT, "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "3 episodes" in out.stdout and "minari.load_dataset('clutch/engagement/backstepping-v0')" in out.stdout
    dataset = _load(tmp_path, "clutch/engagement/backstepping-v0", monkeypatch)
    assert dataset.total_episodes == 3 and dataset.env_spec.id == DIRECT
    assert dataset.observation_space == gym.make(DIRECT).observation_space
    metadata = list(dataset.storage.get_episode_metadata(range(3)))
    assert [m["seed"] for m in metadata] == [0, 1, 2]
    steps = 0
    for episode, meta in zip(dataset.iterate_episodes(), metadata):
        n = len(episode)
        steps += n
        assert episode.observations.shape == (n + 1, 6) and episode.actions.shape == (n, 1)
        assert episode.infos["jerk"].shape == (n + 1,) and np.isnan(episode.infos["jerk"][0])
        assert not episode.terminations[:-1].any() and not episode.truncations[:-1].any()
        assert bool(meta["success"]) and meta["failure"] == "none"  # the backstepping controller engages
        assert episode.terminations[-1]  # success terminates
        assert meta["episode_return"] == pytest.approx(episode.rewards.sum(), rel=1e-9)
        assert meta["episode_length"] == n
        final = _replay(dataset, episode, meta)
        assert final["dissipated_energy"] == pytest.approx(meta["dissipated_energy"], rel=1e-12)
    assert dataset.total_steps == steps


def test_default_task_baseline_is_the_zero_residual_and_noise_varies_it(tmp_path, monkeypatch):
    from clutch_env.dataset import collect

    clean = collect("backstepping", 1, seed=4, out=str(tmp_path), dataset_id="clutch/engagement/clean-v0")
    assert clean.env_spec.id == clutch_env.ENV_ID
    episode = next(clean.iterate_episodes())
    assert not episode.actions.any()  # residual mode: the baseline is action 0
    assert {"base_current", "jerk"} <= set(episode.infos)
    noisy = collect("backstepping", 1, seed=4, noise=0.2, out=str(tmp_path), dataset_id="clutch/engagement/noisy-v0")
    meta = next(iter(noisy.storage.get_episode_metadata([0])))
    episode = next(noisy.iterate_episodes())
    assert episode.actions.std() > 0.1 and np.abs(episode.actions).max() <= 1
    _replay(noisy, episode, meta)
    assert _load(tmp_path, "clutch/engagement/noisy-v0", monkeypatch).total_steps == len(episode)


def test_the_pages_commands_and_snippet(tmp_path):
    """docs/ecosystem.md's dataset commands (2 episodes instead of 100) and Python snippet."""
    lines = [line for b in re.findall(r"^```sh\n(.*?)^```", PAGE, re.S | re.M) for line in b.splitlines()]
    write = next(shlex.split(line) for line in lines if line.startswith("python -m clutch_env dataset"))
    write[write.index("--episodes") + 1] = "2"
    load = next(line for line in lines if line.startswith("MINARI_DATASETS_PATH="))
    root, code = shlex.split(load)[0].split("=", 1)[1], shlex.split(load)[-1]
    run = dict(cwd=tmp_path, capture_output=True, text=True, timeout=300)
    out = subprocess.run([sys.executable, *write[1:]], **run)
    assert out.returncode == 0, out.stderr
    out = subprocess.run([sys.executable, "-c", code], env=dict(os.environ, MINARI_DATASETS_PATH=str(tmp_path / root)), **run)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "2"
    (snippet,) = re.findall(r"^```python\n(.*?)^```", PAGE, re.S | re.M)
    (tmp_path / "snippet.py").write_text(snippet)
    out = subprocess.run([sys.executable, "snippet.py"], **run)
    assert out.returncode == 0, out.stderr
    length, success = out.stdout.split()[:2]
    assert int(length) > 0 and success == "True"


def test_bad_arguments_name_the_field(tmp_path):
    from clutch_env.dataset import collect

    with pytest.raises(ValueError, match="episodes `0`"):
        collect(episodes=0, out=str(tmp_path))
    with pytest.raises(ValueError, match="noise `-1"):
        collect(noise=-1.0, out=str(tmp_path))
    with pytest.raises(clutch_env.InvalidInputError, match=r"^policy: `ramp`.*action_mode=\"residual\".*ClutchEngagementDirect-v1"):
        collect("ramp", 1, out=str(tmp_path))  # a baseline on a residual env of another controller
    with pytest.raises(ValueError, match="policy `greedy`: expected one of backstepping, ramp, pi, random"):
        collect("greedy", 1, out=str(tmp_path))
    collect("random", 1, out=str(tmp_path), env_id=DIRECT)
    with pytest.raises(ValueError, match="already exists"):
        collect("random", 1, out=str(tmp_path), env_id=DIRECT)
    assert not os.environ.get("MINARI_DATASETS_PATH", "").startswith(str(tmp_path))
