"""One report for ``clutch-sim compare`` and ``evaluate`` (issue 35): on the same episodes (a
task's nominal plant and the plants drawn with one seed) both give the same rows, the same
numbers and the same printed cells."""

import json
import os
import subprocess

from clutch_env import BASELINES, _native, evaluate

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_clutch_sim_compare_and_evaluate_report_the_same_numbers(tmp_path):
    path = tmp_path / "compare.json"
    run = subprocess.run(["cargo", "run", "--release", "--quiet", "-p", "baselines", "--bin", "clutch-sim", "--",
                          "compare", "--task", "upshift", "--n", "3", "--seed", "777", "--json", str(path)],
                         cwd=ROOT, capture_output=True, text=True, timeout=1800)
    assert run.returncode == 0, run.stderr[-3000:]
    compare = {title: dict(reports) for title, reports in json.loads(path.read_text())}
    # evaluate's held-out draw of seed 777 is clutch-sim's; its baselines run with the paper's
    # settings, as clutch-sim's.
    scenarios = evaluate.task_scenarios("upshift", 3, 777)
    tables: dict[str, list] = {title: [] for title in compare}
    for name in BASELINES:
        episodes, _ = evaluate.run_policy(evaluate.Policy(name, "upshift"), scenarios, "upshift")
        for title, randomized in (("nominal plant", False), ("randomised plants", True)):
            ours = evaluate.summarize([e for e in episodes if e["randomized"] == randomized])
            theirs = compare[title][name]
            assert (ours["episodes"], ours["success_rate"]) == (theirs["episodes"], theirs["success_rate"])
            assert ours["report"].failure_rate == theirs["failure_rate"]
            assert [label for _, label in evaluate.METRICS] == [label for label, _ in theirs["metrics"]]
            for (key, _), (label, d) in zip(evaluate.METRICS, theirs["metrics"]):
                expected = None if d is None else (d["mean"], d["median"], d["p95"])
                assert ours[key] == expected, (title, name, label)
            tables[title].append((name, ours["report"]))
    # The tables clutch-sim prints are evaluate's (before evaluate's own rows).
    for title, reports in tables.items():
        assert f"### {title}\n\n{_native.report_table(reports)}" in run.stdout, title
