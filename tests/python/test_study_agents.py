"""The study script's agents (env-py/bench/study.py): every agent's own hyperparameter file
exists for every task and holds the entry its action mode reads, so that a study run never
fails after the runs before it have taken their minutes."""

import importlib.util
from pathlib import Path

import pytest

from clutch_env.policy import load_hyperparams, parse_policy_kwargs

STUDY = Path(__file__).resolve().parents[2] / "env-py" / "bench" / "study.py"


def study_module():
    spec = importlib.util.spec_from_file_location("study", STUDY)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


study = study_module()


@pytest.mark.parametrize("agent", sorted(study.OWN))
@pytest.mark.parametrize("task", ["upshift", "downshift", "launch"])
def test_every_agent_has_its_settings_for_every_task(agent, task):
    algo, mode, _ = study.AGENTS[agent]
    _, history, file = study.OWN[agent]
    path = study.HYPERPARAMS / file.format(task="_launch" if task == "launch" else "")
    assert path.exists(), f"{agent} on the {task}: {path} is missing"
    settings = load_hyperparams(algo, mode, str(path))
    assert settings["n_envs"] >= 1 and settings["n_timesteps"] >= 1
    parse_policy_kwargs(settings.get("policy_kwargs", "dict()"))
    assert history >= 0


def test_the_discounted_agent_differs_from_the_fast_mlp_by_its_discount_only():
    for suffix in ("", "_launch"):
        fast = load_hyperparams("ppo", "residual", str(study.HYPERPARAMS / f"fast_ppo{suffix}.yml"))
        discounted = load_hyperparams("ppo", "residual", str(study.HYPERPARAMS / f"fast_discounted{suffix}.yml"))
        assert fast["gamma"] == 1.0 and discounted["gamma"] == 0.995
        assert {k: v for k, v in fast.items() if k != "gamma"} == {k: v for k, v in discounted.items() if k != "gamma"}


def test_the_fine_agent_acts_as_the_v2_ids_with_the_fast_mlps_noise_in_amperes():
    import math

    import clutch_env

    v2 = clutch_env.TASKS["ClutchUpshift-v2"]
    assert study.ENV_OPTIONS["fast_fine"] == {"residual_scale": v2["residual_scale"],
                                               "action_bound": v2["action_bound"]}
    for suffix in ("", "_launch"):
        fast = load_hyperparams("ppo", "residual", str(study.HYPERPARAMS / f"fast_ppo{suffix}.yml"))
        fine = load_hyperparams("ppo", "residual", str(study.HYPERPARAMS / f"fast_fine{suffix}.yml"))
        std = {name: math.exp(parse_policy_kwargs(h["policy_kwargs"])["log_std_init"]) for name, h in
               (("fast", fast), ("fine", fine))}
        # About the same exploration noise in amperes (10 against 11 mA; 2.5 on the launch): fast_ppo
        # acts at the study's 0.375 A per unit.
        assert std["fine"] * v2["residual_scale"] == pytest.approx(std["fast"] * 0.375, rel=0.15)
        strip = lambda h: {k: v for k, v in h.items() if k != "policy_kwargs"}  # noqa: E731
        assert strip(fast) == strip(fine)


def test_the_held_agent_differs_from_the_fast_mlp_by_its_exploration_and_schedule_only():
    import math

    from clutch_env.policy import schedules

    for suffix in ("", "_launch"):
        fast = load_hyperparams("ppo", "residual", str(study.HYPERPARAMS / f"fast_ppo{suffix}.yml"))
        held = load_hyperparams("ppo", "residual", str(study.HYPERPARAMS / f"fast_held{suffix}.yml"))
        assert held["use_sde"] is True and held["sde_sample_freq"] == 16
        assert schedules(held)["learning_rate"](1.0) == pytest.approx(2e-4)
        # 7 mA of held noise at the study's 0.375 A per unit action.
        assert math.exp(parse_policy_kwargs(held["policy_kwargs"])["log_std_init"]) * 0.375 == pytest.approx(0.0069, rel=0.01)
        own = {"use_sde", "sde_sample_freq", "learning_rate", "policy_kwargs"}
        assert {k: v for k, v in fast.items() if k not in own} == {k: v for k, v in held.items() if k not in own}
        strip = lambda h: {k: v for k, v in parse_policy_kwargs(h["policy_kwargs"]).items() if k != "log_std_init"}  # noqa: E731
        assert strip(fast) == strip(held)


def test_the_annealed_agent_is_the_held_agent_with_a_falling_noise():
    for suffix in ("", "_launch"):
        held = load_hyperparams("ppo", "residual", str(study.HYPERPARAMS / f"fast_held{suffix}.yml"))
        anneal = load_hyperparams("ppo", "residual", str(study.HYPERPARAMS / f"fast_anneal{suffix}.yml"))
        assert anneal.pop("log_std_final") == -6.0 and anneal == held
