"""Every option is reachable from keyword arguments; bad options and actions raise clear
errors that name them, and a rejected action leaves the env untouched."""

import json

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import clutch_env
from clutch_env.sb3 import ClutchVecEnv

FRONTS = {
    "env": lambda **kw: clutch_env.ClutchEnv(**kw),
    "vector": lambda **kw: clutch_env.ClutchVectorEnv(2, **kw),
    "sb3": lambda **kw: ClutchVecEnv(2, **kw),
    "make": lambda **kw: gym.make("ClutchEngagementPaper-v0", **kw),
}

# (options, exception, text the message must contain: the option's name)
BAD = [
    ({"bogus": 1}, TypeError, "bogus"),
    ({"time_limit": "long"}, TypeError, "time_limit"),
    ({"time_limit": 0.0}, ValueError, "time_limit"),
    ({"control_period": 5.0}, ValueError, "control_period"),
    ({"control_period": float("nan")}, ValueError, "control_period"),
    ({"threads": 1.5}, TypeError, "threads"),
    ({"observation": "everything"}, ValueError, "observation"),
    ({"action_mode": "telepathic"}, ValueError, "action_mode"),
    ({"residual_scale": -1.0}, ValueError, "residual_scale"),
    ({"action_bound": 10.0}, ValueError, "action_bound"),
    ({"action_mode": "residual", "action_bound": 0.0}, ValueError, "action_bound"),
    ({"action_mode": "residual", "action_bound": float("nan")}, ValueError, "action_bound"),
    ({"action_mode": "residual", "residual_controller": "oracle"}, ValueError, "residual_controller"),
    ({"reward": {"time": "a lot"}}, TypeError, "reward.time"),
    ({"reward": {"speed": 1.0}}, ValueError, "speed"),
    ({"reward": {"rms_jerk": float("inf")}}, ValueError, "reward.rms_jerk"),
    ({"reward": {"failure": -1.0}}, ValueError, "reward.failure"),
    ({"reward": 3}, TypeError, "reward"),
    ({"randomization": {"engine_torque": [150.0, 50.0]}}, ValueError, "randomization.engine_torque"),
    ({"randomization": {"slip_speed": [1.0]}}, ValueError, "randomization.slip_speed"),
    ({"randomization": "wild"}, ValueError, "randomization"),
    ({"sensors": {"delay": -1}}, ValueError, "sensors.delay"),
    ({"sensors": {"position_noise": -1e-3}}, ValueError, "sensors.position_noise"),
    ({"lock": {"slip_threshold": 0.0}}, ValueError, "lock.slip_threshold"),
    ({"limits": {"max_pressure": -1.0}}, ValueError, "limits.max_pressure"),
    ({"params": {"valve": {"spool_mass": -1.0}}}, ValueError, "params.valve.spool_mass"),
    ({"params": {"valve": {"mass": 1.0}}}, ValueError, "mass"),
    ({"params": 42}, TypeError, "params"),
    ({"params": "/nonexistent/params.toml"}, OSError, "params"),
    ({"params": {"scenario": {"initial_actuator": "ajar"}}}, ValueError, "params.scenario.initial_actuator"),
    ({"render_mode": "ascii"}, ValueError, "render_mode"),
    ({"action_repeat": 0}, ValueError, "action_repeat"),
    ({"fixed_plants": [{"valve": {"stroke": -1.0}}]}, ValueError, "fixed_plants[0].valve.stroke"),
    ({"fixed_plants": {"scenario": {}}}, TypeError, "fixed_plants"),
]


@pytest.mark.filterwarnings("ignore:.*render_mode=.ascii.*:UserWarning")
@pytest.mark.parametrize("front", FRONTS.values(), ids=FRONTS.keys())
@pytest.mark.parametrize("options,error,name", BAD, ids=[b[2] + f"-{k}" for k, b in enumerate(BAD)])
def test_bad_options_raise_naming_the_option(front, options, error, name):
    with pytest.raises(error, match=None) as info:
        front(**options)
    assert isinstance(info.value, clutch_env.ClutchEnvError)
    assert name in str(info.value), str(info.value)


def test_vector_specific_arguments():
    with pytest.raises(ValueError, match="num_envs"):
        clutch_env.ClutchVectorEnv(0)
    with pytest.raises(TypeError, match="num_envs"):
        clutch_env.ClutchVectorEnv(2.0)
    with pytest.raises(ValueError, match="autoreset_mode"):
        clutch_env.ClutchVectorEnv(2, autoreset_mode="sometimes")
    with pytest.raises(ValueError, match="autoreset"):
        clutch_env.ClutchVectorEnv(2, autoreset="same_step")
    env = clutch_env.ClutchVectorEnv(2, autoreset_mode="same_step")
    assert env.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=-1)
    with pytest.raises(TypeError, match="seed"):
        env.reset(seed="one")
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=[1, 2, 3])
    with pytest.raises(TypeError, match="reset_mask"):
        env.reset(options={"reset_mask": [True, False]})
    with pytest.raises(ValueError, match="reset_mask"):
        env.reset(options={"reset_mask": np.array([True])})
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"difficulty": 3})


def test_invalid_params_error_lists_fields():
    with pytest.raises(clutch_env.InvalidParamsError) as info:
        clutch_env.ClutchEnv(params={"valve": {"spool_mass": -1.0, "stroke": 0.0}})
    fields = [f for f, _, _ in info.value.errors]
    assert "params.valve.spool_mass" in fields and "params.valve.stroke" in fields


def test_every_option_is_reachable(tmp_path):
    options = {
        "task": "engagement",
        "params": {"scenario": {"engine_torque": 120.0, "initial_actuator": "kiss_point"}},
        "randomization": "nominal",
        "control_period": 2e-3,
        "time_limit": 1.0,
        "observation": "full",
        "sensors": {"position_noise": 1e-6, "pressure_noise": 1e3, "speed_noise": 0.1,
                    "current_noise": 1e-3, "position_step": 1e-6, "pressure_step": 100.0,
                    "speed_step": 0.01, "delay": 3},
        "action_mode": "residual",
        "residual_scale": 0.2,
        "action_bound": 2.5,
        "residual_controller": "pi",
        "residual_settings": {"k_p": 120.0},
        # The reward's weights are the engagement cost's (issue 12: the reward is the cost).
        "reward": {"time": 2.0, "rms_jerk": 0.4, "peak_jerk": 0.2, "lurch": 0.5, "shuffle": 0.3,
                   "current_variation": 0.05, "clamp_load_travel": 2.0, "limiter": 1.5, "failure": 7.0},
        "lock": {"slip_threshold": 2.0, "hold_time": 0.02, "settle_time": 0.3},
        "limits": {"idle_speed": 70.0, "max_pressure": 60e5},
        "threads": 2,
        "action_repeat": 2,
        "fixed_plants": [{"scenario": {"engine_torque": 70.0}}, {"scenario": {"gear": 3}}],
        "carry_temperatures": True,
        "credit": "running",
        # "bounds" scales the sensors set only (test_credit_and_scale.py).
        "observation_scale": "engineering",
    }
    env = clutch_env.ClutchEnv(**options)
    c = env.config
    assert c["params"]["scenario"]["engine_torque"] == 120.0
    assert c["params"]["scenario"]["initial_actuator"] == "kiss_point"
    assert c["randomization"] == clutch_env.nominal_randomization()
    for key in ("task", "control_period", "time_limit", "observation", "action_mode", "residual_scale",
                "action_bound", "residual_controller", "threads", "action_repeat", "carry_temperatures", "credit",
                "observation_scale"):
        assert c[key] == options[key], key
    for key in ("sensors", "reward", "lock", "limits"):
        assert c[key] == options[key], key
    assert [p["scenario"]["engine_torque"] for p in c["fixed_plants"]] == [70.0, 100.0]
    assert set(clutch_env.default_options()) == set(options) | {"autoreset"}
    assert len(env.observation_names) == env.observation_space.shape[0] > 6
    assert (env.action_space.low[0], env.action_space.high[0]) == (-2.5, 2.5)
    # Parameter files (TOML and JSON, any subset of fields).
    (tmp_path / "p.toml").write_text("[scenario]\nengine_torque = 80.0\n")
    (tmp_path / "p.json").write_text(json.dumps({"scenario": {"engine_torque": 90.0}}))
    assert clutch_env.ClutchEnv(params=tmp_path / "p.toml").config["params"]["scenario"]["engine_torque"] == 80.0
    assert clutch_env.ClutchEnv(params=str(tmp_path / "p.json")).config["params"]["scenario"]["engine_torque"] == 90.0
    (tmp_path / "bad.toml").write_text("[scenario]\nengine_torque = 'x'\n")
    with pytest.raises(clutch_env.ParseError, match="params"):
        clutch_env.ClutchEnv(params=tmp_path / "bad.toml")


def test_sensor_delay_holds_the_first_reading():
    env = clutch_env.ClutchEnv(sensors={"delay": 3})
    first, _ = env.reset(seed=0)
    for k in range(3):
        obs, *_ = env.step([-1.0])
        assert np.array_equal(obs[1:], first[1:]) and obs[0] > first[0]
    obs, *_ = env.step([-1.0])
    assert not np.array_equal(obs[1:], first[1:])


def _twins(make):
    a, b = make(), make()
    a.reset(seed=5)
    b.reset(seed=5)
    return a, b


BAD_ACTIONS = [
    (np.array([[0.1, 0.2]], np.float32), ValueError, "shape"),
    (np.zeros(3, np.float32), ValueError, "shape"),
    (np.array(["a"]), TypeError, "dtype"),
    (np.array([1 + 2j]), TypeError, "dtype"),
    (np.array([np.nan], np.float32), ValueError, "NaN"),
    (np.array([np.inf]), ValueError, "inf"),
]


@pytest.mark.parametrize("action,error,text", BAD_ACTIONS, ids=[b[2] + str(k) for k, b in enumerate(BAD_ACTIONS)])
def test_bad_action_raises_and_leaves_env_untouched(action, error, text):
    a, b = _twins(lambda: clutch_env.ClutchEnv(randomization="nominal", sensors={"speed_noise": 1.0}))
    for _ in range(5):
        a.step([0.3])
        b.step([0.3])
    with pytest.raises(error, match=text) as info:
        a.step(action)
    assert isinstance(info.value, clutch_env.ClutchEnvError) and "actions" in str(info.value)
    for _ in range(5):
        out_a, out_b = a.step([-0.5]), b.step([-0.5])
        assert np.array_equal(out_a[0], out_b[0]) and out_a[1] == out_b[1]


def test_bad_vector_actions():
    env = clutch_env.ClutchVectorEnv(3)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros((3, 2), np.float32))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([[0.0], [np.nan], [0.0]], np.float32))
    # Accepted: float64 and (N,) shapes are converted.
    env.step(np.zeros(3))
    env.step(np.zeros((3, 1), np.float64))


def test_actions_outside_the_box_are_clipped():
    a, b = _twins(clutch_env.ClutchEnv)
    out_a, out_b = a.step([5.0]), b.step([1.0])
    assert np.array_equal(out_a[0], out_b[0])
