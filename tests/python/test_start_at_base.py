"""``start_at_base`` (train.start_at_base): a new residual policy's mean is the base controller
exactly, for both backends, and the rule is refused where it means nothing (SAC: no mean head of that form)."""

import pytest

pytest.importorskip("sbx")

import clutch_env  # noqa: E402
from clutch_env import __main__ as cli  # noqa: E402
from clutch_env import evaluate, heldout  # noqa: E402
from clutch_env.policy import Policy  # noqa: E402

HYPERPARAMS = "env-py/bench/hyperparams/fast_zero.yml"


@pytest.mark.parametrize("backend", ["sbx", "sb3"])
def test_an_untrained_policy_scores_the_base_exactly(tmp_path, backend):
    out = tmp_path / backend
    cli.main(["train", "--backend", backend, "--task", "upshift", "--base", "slip_control:tuned",
              "--total-steps", "64", "--n-envs", "4", "--hyperparams", HYPERPARAMS, "--validate-every", "100000",
              "--validation-plants", "1", "--out", str(out), "--no-progress-bar"])
    first = (out / "validation.csv").read_text().splitlines()[1].split(",")
    assert first[0] == "0"
    base, _ = evaluate.mean_cost(Policy("slip_control:tuned", "upshift"), heldout.task_scenarios("upshift", 1, 4242),
                                 "upshift")
    # The validation curve's first point is the untrained policy, on the same draw.
    assert float(first[1]) == pytest.approx(base, abs=1e-6)


def test_start_at_base_needs_ppo():
    with pytest.raises(clutch_env.InvalidInputError, match="start_at_base"):
        cli.main(["train", "--algo", "sac", "--hyperparams", HYPERPARAMS, "--total-steps", "64",
                  "--out", "/nonexistent/x", "--no-progress-bar"])
