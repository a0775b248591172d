"""The learning-curve figure reads every event file of a run (a resumed run writes a second one)."""

import importlib.util
import os
import time

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _module():
    path = os.path.join(ROOT, "env-py", "bench", "learning_curves.py")
    spec = importlib.util.spec_from_file_location("learning_curves", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _log(directory, points):
    from torch.utils.tensorboard import SummaryWriter

    writer = SummaryWriter(str(directory))
    for step, value in points:
        writer.add_scalar("rollout/ep_rew_mean", value, step)
    writer.close()


def test_a_resumed_run_gives_one_curve_over_both_event_files(tmp_path):
    pytest.importorskip("tensorboard")
    curves = _module()
    run = tmp_path / "upshift" / "ppo_residual" / "seed0"
    # First session: steps 0-200; the resumed one repeats step 200 and goes on to 400.
    _log(run / "tb" / "PPO_1", [(0, -9.0), (100, -7.0), (200, -6.0)])
    time.sleep(0.05)
    _log(run / "tb" / "PPO_2", [(200, -5.5), (300, -5.0), (400, -4.0)])
    steps, cost = curves.curve(run)
    assert steps == [0, 100, 200, 300, 400]
    assert cost == [9.0, 7.0, 5.5, 5.0, 4.0]


def test_a_run_without_logs_has_an_empty_curve(tmp_path):
    pytest.importorskip("tensorboard")
    assert _module().curve(tmp_path) == ([], [])


def test_several_roots_draw_one_figure_and_a_missing_root_is_named(tmp_path, monkeypatch, capsys):
    pytest.importorskip("tensorboard")
    curves = _module()
    _log(tmp_path / "a" / "upshift" / "ppo_residual_tuned" / "seed0" / "tb" / "PPO_1", [(0, -5.0), (100, -4.0)])
    _log(tmp_path / "b" / "launch" / "sac_residual_tuned" / "seed0" / "tb" / "SAC_1", [(0, -9.0), (50, -8.0)])
    out = tmp_path / "curves.png"
    monkeypatch.setattr("sys.argv", ["x", "--root", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(out)])
    curves.main()
    assert out.stat().st_size > 0 and "wrote" in capsys.readouterr().out
    monkeypatch.setattr("sys.argv", ["x", "--root", str(tmp_path / "missing"), "--out", str(out)])
    with pytest.raises(SystemExit, match="missing is not a directory"):
        curves.main()
