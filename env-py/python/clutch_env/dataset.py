"""``python -m clutch_env dataset``: engagements as a Minari dataset (the Farama offline-RL format).

Each episode is one engagement of a registered task (``gymnasium.make(env_id)``) driven by a
baseline controller (:mod:`clutch_env.baselines`), optionally with Gaussian action noise for
coverage, or by uniform random actions. The dataset holds, per episode, what the env returned:
``observations`` (steps + 1 rows: the reset observation first), ``actions``, ``rewards``,
``terminations``, ``truncations`` (steps rows) and ``infos``: the per-step info signals
(``jerk`` [m/s³]; in residual mode ``base_current`` [A] and ``clamp_load_ref`` [N], NaN
where the baseline has no reference), steps + 1 rows as Minari stores
infos, the first row (the reset, whose info is empty) NaN. The final info (``success``,
``failure``, ``episode_return`` and the engagement metrics in SI units) is each episode's
metadata (``dataset.storage.get_episode_metadata``), with the episode's reset ``seed``: so
``env.reset(seed=seed)`` and the stored actions replay the episode exactly.

The dataset is written under a dataset root, ``--out`` (else ``MINARI_DATASETS_PATH``, else
Minari's ``~/.minari/datasets``), and loaded with that root::

    MINARI_DATASETS_PATH=DIR python -c "import minari; print(minari.load_dataset('clutch/engagement/backstepping-v0'))"

Needs the ``dataset`` extra: ``pip install "./env-py[dataset]"`` (Minari with HDF5; Python ≥ 3.11).
"""

from __future__ import annotations

import argparse
import os
import warnings
from contextlib import contextmanager
from typing import Any, Callable, Iterator

import numpy as np

from . import _extras, _progress

#: The policies: the baseline controllers, and uniform random actions.
POLICIES = ("backstepping", "ramp", "pi", "random")
#: The default dataset id (Minari's ``namespace/env_name/dataset_name-vN``).
DEFAULT_ID = "clutch/engagement/{policy}-v0"


def _actor(env: Any, policy: str, noise: float, rng: np.random.Generator) -> Callable[[np.ndarray, bool], np.ndarray]:
    """``act(obs, episode_start) -> action`` for ``policy`` on ``env``."""
    from .baselines import POLICIES as BASELINES

    space = env.action_space
    config = env.unwrapped.config
    if policy == "random":
        return lambda obs, start: rng.uniform(space.low, space.high).astype(space.dtype)
    if policy not in BASELINES:
        raise ValueError(f"policy `{policy}`: expected one of {', '.join(POLICIES)}")
    if config["action_mode"] == "residual" and config["residual_controller"] == policy:
        # The residual mode's zero action is this controller's current (``info["base_current"]``).
        base: Callable[[np.ndarray, bool], np.ndarray] = lambda obs, start: np.zeros(space.shape, space.dtype)  # noqa: E731
    elif config["action_mode"] == "residual":
        from . import _options

        raise _options.invalid_input("policy", (
            f"`{policy}` acts on the direct current command, and {env.spec.id if env.spec else 'this env'} has "
            f"action_mode=\"residual\" (its action 0 is the {config['residual_controller']} controller): "
            "pass --env-id ClutchEngagementDirect-v1 (or env_id=...), or the residual's own controller"))
    else:
        controller = BASELINES[policy](env)

        def base(obs: np.ndarray, start: bool) -> np.ndarray:
            return controller.predict(obs, episode_start=[start])[0]

    if noise <= 0:
        return base
    return lambda obs, start: np.clip(base(obs, start) + rng.normal(0.0, noise, space.shape),
                                      space.low, space.high).astype(space.dtype)


def _episode(env: Any, act: Callable[[np.ndarray, bool], np.ndarray], seed: int, index: int):
    """One episode as a Minari ``EpisodeBuffer`` and its final info."""
    from minari.data_collector.episode_buffer import EpisodeBuffer

    from . import _infos

    obs, _ = env.reset(seed=seed)
    observations, actions, rewards, terms, truncs = [obs], [], [], [], []
    step_infos: list[dict[str, Any]] = []
    start = True
    while True:
        action = act(obs, start)
        start = False
        obs, reward, terminated, truncated, info = env.step(action)
        observations.append(obs)
        actions.append(np.asarray(action, env.action_space.dtype))
        rewards.append(float(reward))
        terms.append(bool(terminated))
        truncs.append(bool(truncated))
        step_infos.append(info)
        if terminated or truncated:
            break
    # The per-step signals this env reports (NaN where a step has none); the rest of the final
    # info is the episode's summary.
    keys = [k for k in _infos.STEP_KEYS if any(k in i for i in step_infos)]
    infos = {k: np.array([np.nan] + [float(i.get(k, np.nan)) for i in step_infos]) for k in keys}
    buffer = EpisodeBuffer(id=index, seed=seed, observations=np.array(observations), actions=np.array(actions),
                           rewards=rewards, terminations=terms, truncations=truncs, infos=infos)
    final = {k: v for k, v in step_infos[-1].items() if k not in keys and isinstance(v, (bool, int, float, str, np.number, np.bool_))}
    return buffer, final


@contextmanager
def _root(out: str | None) -> Iterator[None]:
    """Minari's dataset root set to ``out`` (Minari reads ``MINARI_DATASETS_PATH``) for the block."""
    old = os.environ.get("MINARI_DATASETS_PATH")
    if out is not None:
        os.environ["MINARI_DATASETS_PATH"] = os.path.abspath(out)
    try:
        yield
    finally:
        if out is not None:
            if old is None:
                os.environ.pop("MINARI_DATASETS_PATH", None)
            else:
                os.environ["MINARI_DATASETS_PATH"] = old


def collect(policy: str = "backstepping", episodes: int = 10, env_id: str | None = None, seed: int = 0,
            noise: float = 0.0, dataset_id: str | None = None, out: str | None = None,
            progress: bool = False, **options: Any):
    """Writes ``episodes`` engagements of ``env_id`` (default :data:`clutch_env.ENV_ID`) under
    ``policy`` as the Minari dataset ``dataset_id`` under the root ``out``; episode ``k`` is
    reset with seed ``seed + k``. ``progress``: a bar with the lowest episode cost ``J`` so far
    (drawn when stdout is a terminal). Returns the ``MinariDataset``."""
    import gymnasium as gym

    minari = _extras.require("minari", "dataset", "python -m clutch_env dataset")

    from . import ENV_ID, __version__

    if not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes `{episodes}`: expected a whole number ≥ 1")
    if not np.isfinite(noise) or noise < 0:
        raise ValueError(f"noise `{noise}`: expected a finite standard deviation ≥ 0")
    env_id = env_id or ENV_ID
    dataset_id = dataset_id or DEFAULT_ID.format(policy=policy)
    env = gym.make(env_id, **options)
    act = _actor(env, policy, noise, np.random.default_rng(seed))
    results = []
    with _progress.bar(episodes, "dataset", progress, label="best J") as bar:
        for k in range(episodes):
            results.append(_episode(env, act, seed + k, k))
            bar.update(value=results[-1][1].get("cost"))
    buffers, finals = zip(*results)
    name = policy + (f" with Gaussian action noise (std {noise})" if noise > 0 and policy != "random" else "")
    with _root(out), warnings.catch_warnings():
        # No author e-mail or permalink: Minari warns for each field left out.
        warnings.filterwarnings("ignore", message=r".*is set to None", category=UserWarning)
        dataset = minari.create_dataset_from_buffers(
            dataset_id, list(buffers), env=env, eval_env=env.spec, algorithm_name=name,
            author="clutch_env", description=(
                f"{episodes} engagements of {env_id} under the {name} policy (clutch_env "
                f"{__version__}); episode k reset with seed {seed} + k. Episode metadata: the "
                "final info (success, failure, episode_return, engagement metrics in SI units)."),
            requirements=[f"clutch_env=={__version__}"],
        )
        dataset.storage.update_episode_metadata([{k: (str(v) if isinstance(v, str) else v) for k, v in f.items()}
                                                 for f in finals])
    env.close()
    return dataset


def main(args: argparse.Namespace) -> None:
    import json

    options = json.loads(args.env_options) if args.env_options else {}
    dataset = collect(args.policy, args.episodes, args.env_id, args.seed, args.noise, args.dataset_id,
                      args.out, progress=args.progress_bar, **options)
    successes = sum(bool(m["success"]) for m in dataset.storage.get_episode_metadata(range(dataset.total_episodes)))
    root = os.path.abspath(args.out) if args.out else str(__import__("minari").storage.get_dataset_path())
    print(f"wrote {dataset.id}: {dataset.total_episodes} episodes, {dataset.total_steps} steps, "
          f"{successes} successful, under {root}")
    print(f"load: MINARI_DATASETS_PATH={root} python -c \"import minari; print(minari.load_dataset('{dataset.id}'))\"")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The command line of ``dataset``."""
    p.add_argument("--policy", choices=POLICIES, default="backstepping", help="the policy that acts")
    p.add_argument("--episodes", type=int, default=10, help="number of engagements")
    p.add_argument("--env-id", default=None, help="Gymnasium id (None: the default task, ClutchEngagement-v1)")
    p.add_argument("--env-options", default=None, help="JSON object of extra environment options")
    p.add_argument("--seed", type=int, default=0, help="reset seed of the first episode (then +1 each)")
    p.add_argument("--noise", type=float, default=0.0, help="std of Gaussian noise added to the policy's actions")
    p.add_argument("--dataset-id", default=None, help=f"Minari dataset id (None: {DEFAULT_ID})")
    p.add_argument("--out", default=None, help="dataset root (None: MINARI_DATASETS_PATH or ~/.minari/datasets)")
    _progress.add_argument(p)
