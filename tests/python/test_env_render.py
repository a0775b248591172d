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


def test_frames_redraw_only_the_lines_and_render_fps_is_simulated_time(monkeypatch):
    """A frame of a long episode redraws only the lines over the kept background (the full
    figure is drawn again only when an axis range grows or the title changes), and a video
    of one frame per step plays at the simulation's speed.

    What makes a frame cheap is counted (full draws of the canvas), not timed: a time bound
    fails on a slower or loaded machine and says nothing on a faster one."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    full_draws = []
    draw = FigureCanvasAgg.draw

    def counting_draw(canvas, *args, **kwargs):
        full_draws.append(1)
        return draw(canvas, *args, **kwargs)

    monkeypatch.setattr(FigureCanvasAgg, "draw", counting_draw)
    env = clutch_env.ClutchEnv(render_mode="rgb_array", action_mode="residual")
    assert env.metadata["render_fps"] == 1000  # 1 ms steps
    env.reset(seed=0)
    frames = []
    for _ in range(600):
        env.step([0.0])
        frames.append(env.render())
    assert frames[-1].shape == frames[0].shape and not np.array_equal(frames[-1], frames[100])
    # The first frame draws the background; the axes grow a few times as the signals rise.
    assert 1 <= len(full_draws) <= 30, len(full_draws)
    env.close()
    assert clutch_env.ClutchEnv(action_repeat=5).metadata["render_fps"] == 200
    assert clutch_env.ClutchVectorEnv(2, action_repeat=4).metadata["render_fps"] == 250
    assert ClutchVecEnv(2, action_repeat=10).metadata["render_fps"] == 100


def test_record_video_of_an_engagement(tmp_path):
    import gymnasium as gym
    import pytest

    pytest.importorskip("moviepy")
    env = gym.wrappers.RecordVideo(gym.make(clutch_env.ENV_ID, render_mode="rgb_array"),
                                   str(tmp_path), episode_trigger=lambda k: k == 0)
    env.reset(seed=0)
    for _ in range(50):
        env.step(np.zeros(1, np.float32))
    env.close()
    assert list(tmp_path.glob("*.mp4"))
