"""Your own controller scored like the baselines (clutch_env.controller, evaluate's
``module:Class``), and the long commands' progress bar (clutch_env._progress)."""

import io
import os
import subprocess
import sys

import pytest

from clutch_env import _progress, controller, evaluate, tune

CONSTANT = '''
from clutch_env.controller import Controller


class Constant(Controller):
    """A fixed coil current: the same episode as the direct action that commands it."""
    current = 0.3

    def act(self, obs):
        return self.current
'''


def _costs(report_dir):
    import csv

    with open(os.path.join(report_dir, "episodes.csv")) as f:
        return {(r["policy"], r["scenario"]): float(r["cost"]) for r in csv.DictReader(f)}


def test_a_current_controller_runs_the_direct_action_it_commands(tmp_path):
    class Constant(controller.Controller):
        def act(self, obs):
            return 0.75

    scenarios = evaluate.task_scenarios("upshift", 2, 777)
    eps, _ = evaluate.run_policy(evaluate.Policy(Constant, "upshift"), scenarios, "upshift")
    # The same plants in direct mode with the action 0, which maps onto 0.75 A of the 0-1.5 A range.
    direct = {"task": "upshift", "action_mode": "direct", "threads": 1, "fixed_plants": [s["params"] for s in scenarios]}
    assert [e["cost"] for e in eps] == pytest.approx(tune.episode_costs(direct, 3, 0).tolist(), rel=1e-12)


def test_the_spec_and_the_resets_a_controller_sees():
    seen = []

    class Probe(controller.Controller):
        options = {"action_repeat": 5}

        def reset(self, spec):
            super().reset(spec)
            seen.append(spec)

        def act(self, obs):
            assert self.spec.si(obs, "omega_e") == pytest.approx(obs[self.spec.index("omega_e")] * 100)
            return self.spec.current_max

    scenarios = evaluate.task_scenarios("upshift", 1, 777)
    eps, _ = evaluate.run_policy(evaluate.Policy(Probe, "upshift"), scenarios, "upshift")
    assert len(eps) == 2 and len(seen) >= 2  # one reset per env and episode start at least
    spec = seen[0]
    assert spec.names[:4] == ("t", "x_c1", "p_2", "omega_e") and spec.task == "upshift"
    assert spec.period == pytest.approx(5e-3) and (spec.current_min, spec.current_max) == (0.0, 1.5)
    with pytest.raises(ValueError, match="omega_x"):
        spec.index("omega_x")


def test_evaluate_takes_module_and_file_targets_and_names_bad_ones(tmp_path):
    (tmp_path / "constant_ctl.py").write_text(CONSTANT)
    args = [sys.executable, "-m", "clutch_env", "evaluate", "--task", "upshift", "--limit", "2",
            "--out", str(tmp_path / "out"), "slip_control:tuned", "constant_ctl:Constant"]
    out = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "| metric | slip_control (tuned) | Constant |" in out.stdout
    assert "\x1b" not in out.stdout and "it/s" not in out.stderr  # no bar: stdout is not a terminal
    costs = _costs(tmp_path / "out")
    assert {s for _, s in costs} == {s for p, s in costs if p == "Constant"}  # the same plants
    assert controller.is_target("constant_ctl:Constant") and not controller.is_target("slip_control:tuned")
    assert callable(controller.load(f"{tmp_path / 'constant_ctl.py'}:Constant"))
    with pytest.raises(ValueError, match="no 'Missing'"):
        controller.load(f"{tmp_path / 'constant_ctl.py'}:Missing")
    with pytest.raises(ValueError, match="cannot import"):
        controller.load("no_such_module_here:Thing")


def test_a_controller_needs_reset_act_and_a_known_output():
    class NoAct:
        def reset(self, spec):
            pass

    with pytest.raises(TypeError, match="act"):
        controller.ControllerPolicy(NoAct)

    class Residual(controller.Controller):
        options = {"action_mode": "residual"}

    with pytest.raises(ValueError, match="output"):
        controller.ControllerPolicy(Residual)


def test_progress_bar_shows_the_best_value_only_when_asked_and_on_a_terminal():
    assert not _progress.wanted(True, io.StringIO())  # not a terminal
    assert not _progress.wanted(False, sys.stdout)
    stream = io.StringIO()
    with _progress.bar(3, "tune", label="best J", file=stream, force=True) as bar:
        for value in (5.0, 3.25, 4.0):
            bar.update(value=value)
    assert bar.best == 3.25 and "best J 3.25" in stream.getvalue() and "3/3" in stream.getvalue()
    quiet = io.StringIO()
    with _progress.bar(3, "tune", enabled=False, file=quiet) as bar:
        bar.update(value=1.0)
    assert quiet.getvalue() == "" and bar.best == 1.0


@pytest.mark.parametrize("command", ["tune", "fit", "evaluate", "dataset", "train"])
def test_every_long_command_takes_the_progress_flags(command):
    import argparse
    import importlib

    p = argparse.ArgumentParser()
    importlib.import_module(f"clutch_env.{command}").add_arguments(p)
    assert "--no-progress-bar" in p.format_help() and "--progress-bar" in p.format_help()
