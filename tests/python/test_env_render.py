"""render_mode="rgb_array" gives images of the episode; "human" runs headless silently."""

import warnings

import numpy as np

import clutch_env
from clutch_env.sb3 import ClutchVecEnv


def test_rgb_array():
    env = clutch_env.ClutchEnv(render_mode="rgb_array", action_mode="residual")
    env.reset(seed=0)
    for _ in range(300):
        env.step([0.0])
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.shape[0] > 100 and frame.shape[1] > 100
    assert frame.std() > 10  # something is drawn
    env.close()


def test_vector_and_sb3_frames():
    vec = clutch_env.ClutchVectorEnv(2, render_mode="rgb_array", time_limit=0.05)
    vec.reset(seed=0)
    for _ in range(80):  # across an autoreset
        vec.step(np.zeros((2, 1), np.float32))
    frames = vec.render()
    assert len(frames) == 2 and all(f.dtype == np.uint8 for f in frames)
    sb3 = ClutchVecEnv(2, render_mode="rgb_array")
    sb3.reset()
    sb3.step(np.zeros((2, 1), np.float32))
    image = sb3.render()
    assert image.ndim == 3 and image.dtype == np.uint8


def test_human_mode_headless_without_warnings():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = clutch_env.ClutchEnv(render_mode="human", time_limit=0.1)
        env.reset(seed=0)
        for _ in range(100):
            _, _, term, trunc, _ = env.step([0.0])
        assert env.render() is None
        env.close()
        env.close()
    assert [str(w.message) for w in caught] == []


def test_render_without_mode_warns():
    env = clutch_env.ClutchEnv()
    env.reset(seed=0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert env.render() is None
    assert caught
