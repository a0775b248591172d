"""The extras match the commands (`[train]` runs `train` and `evaluate`, `[fit]` `fit` and `tune`)
and a missing optional package names the extra that brings it."""

import os
import re
import sys

import pytest

from clutch_env import _extras

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _extras_of_pyproject():
    tomllib = pytest.importorskip("tomllib") if sys.version_info >= (3, 11) else pytest.importorskip("tomli")
    with open(os.path.join(ROOT, "env-py", "pyproject.toml"), "rb") as f:
        extras = tomllib.load(f)["project"]["optional-dependencies"]
    return {name: {re.split(r"[<>=;\[ ]", r)[0].lower() for r in reqs} for name, reqs in extras.items()}


def test_each_extra_brings_what_its_commands_import():
    extras = _extras_of_pyproject()
    # train: SB3, the zoo-style YAML, TensorBoard, the progress bar; evaluate: SciPy's intervals, plots.
    assert {"stable-baselines3", "pyyaml", "tensorboard", "tqdm", "rich", "matplotlib", "scipy"} <= extras["train"]
    assert {"cma", "matplotlib", "tqdm"} <= extras["fit"]  # fit and tune
    assert {"minari", "tqdm"} <= extras["dataset"]


def test_a_missing_optional_package_names_its_extra():
    with pytest.raises(ModuleNotFoundError, match=r"the \[fit\] extra brings: pip install \"./env-py\[fit\]\""):
        _extras.require("no_such_package_for_clutch_env", "fit", "python -m clutch_env tune")
    assert _extras.require("json", "train", "x").dumps([]) == "[]"
