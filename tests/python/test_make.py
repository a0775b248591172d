"""The README's two commands: what `make demo` and `make test` run, in which order, and the
demo's upshift comparison (issues #14, #34)."""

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


def test_make_demo_installs_the_package_and_builds_only_what_it_runs():
    lines = _dry_run("demo")
    install = _first(lines, "pip install --quiet --no-build-isolation ./env-py")
    assert install < _first(lines, "-m clutch_env demo")
    assert not any("cargo build" in line or "zenoh" in line or "clutch-sim" in line for line in lines), lines


def test_demo_compares_three_controllers_on_the_upshift(tmp_path):
    text = demo.demo(plants=2, out=str(tmp_path))
    assert (tmp_path / "upshift.png").stat().st_size > 10_000
    for name in demo.CONTROLLERS:
        assert f"| {name} | nominal " in text and f"| {name} | 2 drawn (mean) " in text
    for header in ("J [-]", "time [s]", "energy [kJ]", "peak jerk [m/s³]", "success"):
        assert header in text
    assert "| 1/1 " in text and "| 2/2 " in text
    # The demo's controllers alone are evaluate's classical rows: the same J on the nominal plant.
    from clutch_env import evaluate

    nominal = evaluate.task_scenarios("upshift", 1, 777)[:1]
    eps, _ = evaluate.run_policy(evaluate.Policy("slip_control:tuned", "upshift"), nominal, "upshift")
    row = next(line for line in text.splitlines() if line.startswith("| slip control (tuned) | nominal"))
    assert f"| {eps[0]['cost']:.2f} " in row


def test_licenses_match_cargo():
    cargo = open(os.path.join(ROOT, "Cargo.toml")).read()
    assert 'license = "MIT OR Apache-2.0"' in cargo
    mit = open(os.path.join(ROOT, "LICENSE-MIT")).read()
    apache = open(os.path.join(ROOT, "LICENSE-APACHE")).read()
    assert "MIT License" in mit and "the clutch-env authors" in mit
    assert "Apache License" in apache and "Version 2.0" in apache and "the clutch-env authors" in apache
