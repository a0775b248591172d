"""evaluate on a task (issue 12): paper and tuned rows, normalised score, cost intervals,
unique labels, identical files from identical inputs."""

import pytest

from clutch_env import __main__ as cli
from clutch_env import evaluate


def test_task_evaluation_is_reproducible_and_scores_every_policy(tmp_path):
    # Small: two policies, the nominal plant and 3 drawn ones (bootstrap intervals need 3).
    args = ["evaluate", "ramp", "backstepping:tuned", "--task", "downshift", "--limit", "3"]
    cli.main(args + ["--out", str(tmp_path / "a")])
    cli.main(args + ["--out", str(tmp_path / "b")])
    for name in ("results.md", "results.csv", "episodes.csv"):
        assert (tmp_path / "a" / name).read_text() == (tmp_path / "b" / name).read_text(), name
    md = (tmp_path / "a" / "results.md").read_text()
    assert "ramp (paper)" in md and "backstepping (tuned)" in md
    assert "| normalised score | 0.0 |" in md and "J mean [95 % CI]" in md
    randomised = md.split("### randomised plants")[1]
    score = randomised.split("| normalised score |")[1].split("\n")[0].split("|")
    assert float(score[0]) == 0.0 and float(score[1]) == 100.0


def test_two_policies_with_one_label_are_refused(tmp_path):
    with pytest.raises(ValueError, match="second policy labelled"):
        cli.main(["evaluate", "ramp", "ramp", "--task", "upshift", "--limit", "1", "--out", str(tmp_path)])


def test_scores_are_relative_to_the_ramp_and_the_best_tuned():
    rows = {"ramp (paper)": {"cost": (6.0,)}, "backstepping (tuned)": {"cost": (2.0,)},
            "backstepping (paper)": {"cost": (4.0,)}, "my-agent": {"cost": (1.0,)}}
    s = evaluate.normalised_scores(rows)
    assert s == {"ramp (paper)": 0.0, "backstepping (tuned)": 100.0, "backstepping (paper)": 50.0, "my-agent": 125.0}
