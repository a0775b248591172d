"""The judder-prone lining family: friction falling with slip speed beyond the driveline's
self-excitation threshold (docs/MODEL.md §6.5), where the launch's long slip judders."""

import numpy as np

from clutch_env import evaluate


def _mean(task, overlay, key, plants=4):
    scenarios = evaluate.task_scenarios(task, plants, 777, overlay)[1:]
    episodes, _ = evaluate.run_policy(evaluate.Policy("slip_control:tuned", task), scenarios, task)
    return float(np.mean([e[key] for e in episodes]))


def test_the_family_draws_slopes_beyond_the_self_excitation_threshold():
    slope = evaluate.load_family("judder_prone_lining")["options"]["randomization"]["friction_slope"]
    assert slope[1] < -0.006  # the threshold measured by env-core/tests/thermal.rs


def test_tuned_slip_control_judders_on_the_launch_of_the_family():
    plant, _ = evaluate.family_options("judder_prone_lining")
    task_jerk, family_jerk = _mean("launch", None, "rms_jerk"), _mean("launch", plant, "rms_jerk")
    # The same plants but for the lining: the self-excited torsional mode multiplies the jerk.
    assert family_jerk > 2.5 * task_jerk, (task_jerk, family_jerk)
