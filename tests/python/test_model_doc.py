"""docs/MODEL.md documents every parameter with the code's default (docs/check_model_doc.py)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CLUTCH_SIM = os.path.join(ROOT, "target", "release", "clutch-sim")


def test_parameter_table_matches_the_code():
    if not os.path.exists(CLUTCH_SIM):
        pytest.skip("needs the release clutch-sim (make test builds it before the Python tests)")
    run = subprocess.run([sys.executable, os.path.join(ROOT, "docs", "check_model_doc.py"), CLUTCH_SIM],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
