"""The README's two commands: what `make demo` and `make test` run, in which order, and the
demo's Gymnasium front (issue #14)."""

import os
import shutil
import subprocess

import pytest

from clutch_env import demo

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _dry_run(target: str) -> list[str]:
    if shutil.which("make") is None:
        pytest.skip("no make")
    out = subprocess.run(["make", "-n", "--no-print-directory", target], cwd=ROOT,
                         capture_output=True, text=True, check=True)
    return out.stdout.splitlines()


def _first(lines: list[str], text: str) -> int:
    return next(k for k, line in enumerate(lines) if text in line)


def test_make_test_installs_the_package_before_any_check_can_fail():
    lines = _dry_run("test")
    install = _first(lines, "pip install --quiet --no-build-isolation ./env-py")
    assert install < _first(lines, "cargo fmt") < _first(lines, "cargo clippy")
    assert _first(lines, "cargo clippy") < _first(lines, "cargo test") < _first(lines, "pytest")


def test_make_demo_installs_the_package_and_runs_the_gymnasium_front():
    lines = _dry_run("demo")
    install = _first(lines, "pip install --quiet --no-build-isolation ./env-py")
    assert install < _first(lines, "-m clutch_env demo")
    assert _first(lines, "clutch-sim engage") < _first(lines, "plot.py")


def test_demo_prints_the_metrics_with_units():
    info = demo.run()
    text = demo.report(info)
    assert info["is_success"]
    for label, unit in [("engagement time", "s"), ("dissipated energy", "kJ"), ("RMS jerk", "m/s³"),
                        ("shuffle", "%"), ("min engine speed", "rad/s")]:
        assert f"{label} [{unit}]: " in text
    assert "dissipated energy [kJ]: 10.48" in text  # the README's nominal backstepping run


def test_licenses_match_cargo():
    cargo = open(os.path.join(ROOT, "Cargo.toml")).read()
    assert 'license = "MIT OR Apache-2.0"' in cargo
    mit = open(os.path.join(ROOT, "LICENSE-MIT")).read()
    apache = open(os.path.join(ROOT, "LICENSE-APACHE")).read()
    assert "MIT License" in mit and "the clutch-env authors" in mit
    assert "Apache License" in apache and "Version 2.0" in apache and "the clutch-env authors" in apache
