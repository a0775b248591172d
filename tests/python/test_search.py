"""``python -m clutch_env search``: CMA-ES on a trained run's deterministic cost. Its actor is
the model's deterministic policy exactly, it lowers the cost of a bad policy, the run it writes
reproduces the validation cost it records, and bad input is refused with the field named."""

import json
import shutil

import numpy as np
import pytest

pytest.importorskip("sbx")
pytest.importorskip("cma")

import clutch_env  # noqa: E402
from clutch_env import __main__ as cli  # noqa: E402
from clutch_env import evaluate, heldout, search, train  # noqa: E402
from clutch_env.policy import Policy  # noqa: E402

HYPERPARAMS = "env-py/bench/hyperparams/fast_zero.yml"


def trained(tmp_path, backend):
    out = tmp_path / backend
    cli.main(["train", "--backend", backend, "--task", "upshift", "--base", "slip_control:tuned",
              "--total-steps", "64", "--n-envs", "4", "--hyperparams", HYPERPARAMS, "--validate-every", "100000",
              "--validation-plants", "1", "--out", str(out), "--no-progress-bar"])
    return out


@pytest.mark.parametrize("backend", ["sbx", "sb3"])
def test_the_actor_is_the_models_deterministic_policy_and_writes_back(tmp_path, backend):
    run = trained(tmp_path, backend)
    policy = Policy(str(run), "upshift")
    actor = search.Actor(policy.model, backend)
    x = actor.vector("all")
    rng = np.random.default_rng(0)
    x = x + 0.3 * rng.standard_normal(x.shape)  # a head away from zero: the actions vary
    actor.write(policy.model, x, "all")
    obs = np.asarray(rng.standard_normal((8, policy.model.observation_space.shape[0])), np.float32)
    weights, biases = search.Actor(policy.model, backend).unflatten(x[None], "all")
    expected, _ = policy.model.predict(obs, deterministic=True)
    assert np.abs(expected).max() > 1e-3
    assert actor.act(obs, weights, biases) == pytest.approx(expected, abs=1e-5)


def test_search_lowers_the_cost_of_a_bad_policy_and_its_run_reproduces_it(tmp_path):
    run = trained(tmp_path, "sbx")
    # A bad start: a constant residual of +0.4 (of the residual scale) on every observation.
    policy = Policy(str(run), "upshift")
    actor = search.Actor(policy.model, "sbx")
    x = actor.vector("head")
    x[:] = 0.0
    x[-1] = 0.4
    actor.write(policy.model, x, "head")
    bad = tmp_path / "bad"
    shutil.copytree(run, bad)
    policy.model.save(str(bad / "model.zip"))

    out = tmp_path / "searched"
    cli.main(["search", "--run", str(bad), "--out", str(out), "--generations", "6", "--popsize", "8",
              "--plants", "2", "--sigma0", "0.1", "--validate-every", "2", "--validation-plants", "1"])
    record = json.loads((out / "run.json").read_text())
    found = record["search"]
    assert found["validation"]["best_cost"] < found["validation"]["start_cost"] - 0.05
    assert found["episodes"] == 6 * 8 * 2 and found["parameters"] == 65
    assert record["env_options"] == json.loads((bad / "run.json").read_text())["env_options"]
    # The written run is the policy the search validated: evaluate reproduces its cost.
    cost, _ = evaluate.mean_cost(Policy(str(out), "upshift"),
                                 heldout.task_scenarios("upshift", 1, train.VALIDATION_SEED), "upshift")
    assert cost == pytest.approx(found["validation"]["best_cost"], abs=1e-4)
    lines = (out / "search.csv").read_text().splitlines()
    assert lines[0] == "generation,mean_cost,best_cost,sigma" and len(lines) == 7


@pytest.mark.parametrize("option, value, message", [
    ("--layers", "middle", "invalid choice"),
    ("--popsize", "2", "popsize: 2 must lie in [4, 256]"),
    ("--plants", "0", "plants: 0 must lie in [1, 1024]"),
    ("--sigma0", "nan", "sigma0: nan: must be within"),
])
def test_bad_options_are_refused_before_any_episode(tmp_path, option, value, message):
    run = trained(tmp_path, "sbx")
    error = SystemExit if option == "--layers" else clutch_env.InvalidInputError
    with pytest.raises(error) as info:
        cli.main(["search", "--run", str(run), "--out", str(tmp_path / "o"), option, value])
    if error is not SystemExit:
        assert message in str(info.value)
    assert not (tmp_path / "o").exists()


def test_a_run_it_cannot_search_is_refused_with_the_reason(tmp_path):
    run = trained(tmp_path, "sbx")
    with pytest.raises(clutch_env.InvalidInputError, match="must not be the run searched from"):
        search.search(str(run), str(run), generations=1)
    history = tmp_path / "history"
    shutil.copytree(run, history)
    record = json.loads((history / "run.json").read_text())
    (history / "run.json").write_text(json.dumps({**record, "history": 4}))
    with pytest.raises(clutch_env.InvalidInputError, match="without history or privileged critic"):
        search.search(str(history), str(tmp_path / "o"), generations=1)


def test_an_interrupted_search_resumes_to_the_uninterrupted_result(tmp_path):
    run = trained(tmp_path, "sbx")
    common = dict(popsize=4, plants=1, sigma0=0.1, validate_every=2, validation_plants=1)
    whole = search.search(str(run), str(tmp_path / "whole"), generations=4, **common)
    search.search(str(run), str(tmp_path / "parts"), generations=2, **common)
    parts = search.search(str(run), str(tmp_path / "parts"), generations=4, **common)
    assert parts["validation"] == whole["validation"]
    assert (tmp_path / "parts" / "search.csv").read_text() == (tmp_path / "whole" / "search.csv").read_text()
    # Another search's directory is not overwritten.
    with pytest.raises(clutch_env.InvalidInputError, match="holds a search with other popsize"):
        search.search(str(run), str(tmp_path / "parts"), generations=4, **{**common, "popsize": 5})


def test_every_layer_is_searched_with_a_diagonal_covariance_and_the_run_reproduces(tmp_path):
    run = trained(tmp_path, "sbx")
    found = search.search(str(run), str(tmp_path / "all"), generations=2, popsize=4, plants=1, sigma0=0.05,
                          layers="all", validate_every=1, validation_plants=1)
    actor = search.Actor(Policy(str(run), "upshift").model, "sbx")
    assert found["parameters"] == actor.vector("all").size > 4000
    cost, _ = evaluate.mean_cost(Policy(str(tmp_path / "all"), "upshift"),
                                 heldout.task_scenarios("upshift", 1, train.VALIDATION_SEED), "upshift")
    assert cost == pytest.approx(found["validation"]["best_cost"], abs=1e-4)
