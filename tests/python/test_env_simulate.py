"""clutch_env.simulate: open-loop trajectories as numpy arrays."""

import numpy as np
import pytest

import clutch_env


def test_fig6_profile():
    traj = clutch_env.simulate("fig6")
    t = traj["t"]
    assert t.dtype == np.float64 and t[0] == 0 and t[-1] == pytest.approx(1.4)
    assert len(t) == 1401 and all(len(v) == len(t) for v in traj.values())
    assert {"i_c", "x_c1", "x_c2", "n_c", "omega_e", "line_p1", "line_q6"} <= set(traj)
    # Closed at rest, opened by full current (clamp load gone), closed again at the end.
    assert traj["n_c"][0] > 4e3 and traj["n_c"][400] == 0 and traj["n_c"][-1] > 4e3
    assert traj["x_c1"].max() > 8e-3


def test_custom_profile_params_and_csv(tmp_path):
    samples = [(0.0, 1.5), (0.2, 1.5), (0.3, 0.0)]
    a = clutch_env.simulate(samples, initial="open", duration=0.4, params={"scenario": {"engine_torque": 60.0}})
    assert len(a["t"]) == 401
    csv = tmp_path / "p.csv"
    csv.write_text("t,i_c\n0,1.5\n0.2,1.5\n0.3,0\n")
    b = clutch_env.simulate(csv, initial="open", duration=0.4, params={"scenario": {"engine_torque": 60.0}})
    assert np.array_equal(a["x_c1"], b["x_c1"])
    c = clutch_env.simulate(np.array(samples), initial="open", duration=0.4, control_period=2e-3)
    assert len(c["t"]) == 201


def test_bad_inputs():
    with pytest.raises(ValueError, match="profile"):
        clutch_env.simulate([(0.0, 1.0), (0.0, 2.0)])
    with pytest.raises(ValueError, match="profile"):
        clutch_env.simulate(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="initial"):
        clutch_env.simulate(initial="ajar")
    with pytest.raises(ValueError, match="params.valve.spool_mass"):
        clutch_env.simulate(params={"valve": {"spool_mass": -1.0}})
    with pytest.raises(ValueError, match="duration"):
        clutch_env.simulate(duration=-1.0)
    with pytest.raises(OSError):
        clutch_env.simulate("/nonexistent.csv")
