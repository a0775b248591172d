"""The helpers every front shares: configuration, spec, seeding and reset masks."""

import json

import numpy as np
import pytest
from conftest import assert_same
from gymnasium.vector import AutoresetMode

import clutch_env
from clutch_env import _native, _options, _seeding
from clutch_env._spec import Spec
from clutch_env.sb3 import ClutchVecEnv


def never(seed=None):
    """An ``rng`` argument that must not be called."""
    raise AssertionError("no seed should be drawn")


# -- configuration ----------------------------------------------------------------------
def test_native_config_sets_the_fronts_autoreset_and_defaults():
    config, path = _options.native_config(
        {"time_limit": 0.5}, where="F", autoreset="disabled", why="F decides", defaults={"threads": 1}
    )
    assert config == {"threads": 1, "time_limit": 0.5, "autoreset": "disabled"} and path is None
    config, _ = _options.native_config({"threads": 3}, where="F", autoreset="same_step", why="",
                                       defaults={"threads": 1})
    assert config["threads"] == 3  # an option wins over the front's default
    with pytest.raises(clutch_env.InvalidInputError, match="autoreset: F decides") as info:
        _options.native_config({"autoreset": "same_step"}, where="F", autoreset="disabled", why="F decides")
    assert info.value.field == "autoreset"


def test_portable_config_reads_a_params_file_as_the_local_fronts_do(tmp_path):
    (tmp_path / "p.toml").write_text("[scenario]\nengine_torque = 80.0\n")
    front = dict(where="F", autoreset="next_step", why="")
    config = _options.portable_config({"params": tmp_path / "p.toml", "time_limit": 0.5}, **front)
    local = clutch_env.ClutchVectorEnv(2, params=tmp_path / "p.toml", time_limit=0.5)
    assert config["params"] == local.config["params"]
    assert config["params"]["scenario"]["engine_torque"] == 80.0
    # The resolved config of the portable options is the local front's.
    assert json.loads(_native.VecEnv(json.dumps(config), 2).config_json) == local.config
    (tmp_path / "bad.toml").write_text("[scenario]\nengine_torque = 'x'\n")
    with pytest.raises(clutch_env.ParseError, match="params"):
        _options.portable_config({"params": tmp_path / "bad.toml"}, **front)
    with pytest.raises(clutch_env.ClutchIOError, match="params"):
        _options.portable_config({"params": tmp_path / "missing.toml"}, **front)


def test_autoreset_table_and_parser():
    assert set(_options.AUTORESET_OPTIONS) == set(AutoresetMode)
    for mode, name in _options.AUTORESET_OPTIONS.items():
        for spelling in (mode, mode.value, mode.name, name):
            assert _options.parse_autoreset_mode(spelling) is mode
        assert clutch_env.ClutchVectorEnv(1, autoreset_mode=mode).config["autoreset"] == name
    with pytest.raises(clutch_env.InvalidTypeError, match="autoreset_mode"):
        _options.parse_autoreset_mode(1)


def test_actions_array_shapes_follow_the_action_dimension():
    assert _options.actions_array([[0.5], [1.0]], 2, 1, single=False).tolist() == [0.5, 1.0]
    assert _options.actions_array([0.5, 1.0], 2, 1, single=False).shape == (2,)
    assert _options.actions_array(0.5, 1, 1, single=True).shape == (1,)
    assert _options.actions_array([[1, 2], [3, 4]], 2, 2, single=False).tolist() == [1, 2, 3, 4]
    with pytest.raises(clutch_env.InvalidInputError, match=r"expected \(2, 2\)"):
        _options.actions_array([1.0, 2.0], 2, 2, single=False)


def test_actions_array_fast_path_is_the_general_path():
    """float32 arrays of the exact shape skip the general checks and go to the native step as
    they are (any layout: it reads C order); the native step then gets the same actions."""
    a = np.arange(6, dtype=np.float32).reshape(3, 2) / 8
    fast = _options.actions_array(a, 3, 2, single=False)
    assert fast is a
    for other in (a.astype(np.float64), np.asfortranarray(a), a.tolist(), a[:, ::-1][:, ::-1]):
        # What the native step reads: the entries in C order.
        assert np.array_equal(np.ravel(_options.actions_array(other, 3, 2, single=False)), a.ravel())
    assert np.shares_memory(_options.actions_array(a[0], 1, 2, single=True), a)
    # A wrong shape in float32 still gets the general path's error.
    with pytest.raises(clutch_env.InvalidInputError, match=r"shape \(2, 3\)"):
        _options.actions_array(np.zeros((2, 3), np.float32), 3, 2, single=False)
    # The native step reads any layout in C order: the same step from each, with one and
    # with two action entries (a Fortran-ordered array's memory order is not C order).
    coordinated = {"task": "launch", "action_mode": "coordinated"}
    for config, rows in (({}, [[0.3], [-0.2], [0.9]]),
                         (coordinated, [[0.3, 0.8], [-0.2, -0.9], [0.9, 0.1]])):
        c_order = np.array(rows, np.float32)
        dim = c_order.shape[1]
        padded = np.zeros((3, 2 * dim), np.float32)
        padded[:, ::2] = c_order
        layouts = [c_order, np.asfortranarray(c_order), padded[:, ::2]]
        if dim == 1:
            layouts.append(c_order.reshape(3))
        else:
            assert not layouts[1].flags.c_contiguous

        def run(actions):
            env = _native.VecEnv(json.dumps(config), 3)
            env.reset(0)
            for _ in range(3):
                obs = env.step(_options.actions_array(actions, 3, dim, single=False))[0]
            return obs, env.plant_columns(["omega_e", "f_m", "x_c1"])

        first = run(layouts[0])
        for actions in layouts[1:]:
            obs, plant = run(actions)
            assert np.array_equal(obs, first[0]) and np.array_equal(plant, first[1])
        # And the entries do matter: other actions give another step.
        assert not np.array_equal(run(c_order[::-1].copy())[1], first[1])


def test_step_infos_fast_path_equals_the_masked_path():
    """The per-step infos of a complete step (every row, no NaN: the native arrays as they
    are) equal what ``_put`` builds, ±inf included; every ``_key`` mask is its own array."""
    from clutch_env import _infos

    def general(info, mask):
        out = {}
        for key in _infos.STEP_KEYS:
            if key in info:
                _infos._put(out, key, info[key], mask & ~np.isnan(info[key]), float)
        return out

    rows = {
        "finite": np.array([0.5, -2.0, 3.0, 0.0]),
        "inf": np.array([np.inf, 1.0, 2.0, 0.0]),
        "both infs": np.array([np.inf, -np.inf, 2.0, -0.0]),
        "nan": np.array([0.5, np.nan, 3.0, 0.0]),
    }
    masks = [np.ones(4, bool), np.array([True, False, True, True]), np.zeros(4, bool)]
    for name, values in rows.items():
        for mask in masks:
            whole = ("jerk", "clamp_load_ref") if name != "nan" and mask.all() else ()
            for complete in {(), whole, whole[:1]}:
                info = {"jerk": values.copy(), "clamp_load_ref": values[::-1].copy()}
                out: dict = {}
                _infos._add_step(out, info, mask.copy(), complete)
                assert_same(out, general(info, mask))
                masks_out = [v for k, v in out.items() if k.startswith("_")]
                assert len({id(m) for m in masks_out}) == len(masks_out)


@pytest.mark.parametrize("mode", ["direct", "residual"])
@pytest.mark.parametrize("autoreset", ["next_step", "same_step"])
def test_native_complete_fact_is_its_definition_and_changes_no_info(mode, autoreset):
    """The native step's ``complete`` (the per-step arrays with no env autoreset in the step
    and no NaN) is exactly its definition, and the infos built with it equal the infos built
    without it (the remote client's replies have no such fact), over steps with ends, resets
    and NaN entries (the residual baseline's ``clamp_load_ref`` before contact)."""
    from clutch_env import _infos

    n = 5
    config = {"action_mode": mode, "autoreset": autoreset, "time_limit": 0.03}
    env = _native.VecEnv(json.dumps(config), n)
    env.reset(0)
    seen = set()
    for t in range(200):
        actions = np.full(n, 0.9 if t % 70 < 35 else -0.9, np.float32)
        obs, rewards, terminated, truncated, info = env.step(actions)
        definition = tuple(
            k for k in _infos.STEP_KEYS
            if k in info and not info["reset_in_step"].any() and not np.isnan(info[k]).any()
        )
        assert info["complete"] == definition
        seen.add(definition)
        done, episode_ended = _infos.step_ends(info, terminated, truncated)
        without = {k: v for k, v in info.items() if k != "complete"}
        for same_step in (False, True):
            assert_same(_infos.vector_infos(info, done, episode_ended, same_step),
                        _infos.vector_infos(without, done, episode_ended, same_step))
    # Complete arrays were seen, and incomplete ones: next-step autoresets, and the residual
    # baseline's NaN reference before contact.
    assert "jerk" in set().union(*seen)
    assert (() in seen) == (autoreset == "next_step")
    if mode == "residual":
        assert ("jerk", "base_current") in seen


# -- spec --------------------------------------------------------------------------------
def test_spec_reads_the_native_tables():
    native = _native.VecEnv(json.dumps({"observation": "full"}), 2)
    spec = Spec.of(native)
    assert spec.config == json.loads(native.config_json)
    rows = native.signals()
    assert spec.observation_names == tuple(r[0] for r in rows)
    assert spec.observation_space.shape == (len(rows),) == (native.obs_dim,)
    assert np.array_equal(spec.observation_space.low, np.array([r[3] for r in rows], np.float32))
    assert spec.action_space.dtype == np.float32 and spec.action_dim == len(spec.action_names) >= 1
    env = clutch_env.ClutchVectorEnv(2, observation="full")
    assert env.single_observation_space == spec.observation_space
    assert env.single_action_space == spec.action_space
    assert ClutchVecEnv(2, observation="full").action_space == spec.action_space


# -- seeding -----------------------------------------------------------------------------
def test_seeding_rules():
    s = _seeding.Seeding(3)
    # Never seeded: every None draws a seed (from one generator per reset).
    seeds = s.seeds([4, None, 6], lambda: np.random.default_rng(0), full=False)
    assert seeds[0] == 4 and seeds[2] == 6 and isinstance(seeds[1], int)
    assert not s.seeded  # a masked reset seeds only some envs
    drawn = s.seeds(None, lambda: np.random.default_rng(1))
    assert drawn == [drawn[0]] * 3 and isinstance(drawn[0], int)  # one seed for all, as an int
    assert s.seeded
    # Seeded: None keeps an env's stream going, nothing is drawn.
    assert s.seeds([1, None, np.uint64(2)], never) == [1, None, 2]
    assert s.seeds(None, never) == [None] * 3
    assert s.seeds(7, never) == [7] * 3
    assert _seeding.Seeding(2).seeds([1, 2], never) == [1, 2]


@pytest.mark.parametrize(
    "seed,error,text",
    [
        (-1, clutch_env.InvalidInputError, "seed"),
        (2**64, clutch_env.InvalidInputError, "seed"),
        (True, clutch_env.InvalidTypeError, "seed"),
        (1.5, clutch_env.InvalidTypeError, "seed"),
        ([1, 2], clutch_env.InvalidInputError, "2 entries for 3 envs"),
        ([1, "x", 3], clutch_env.InvalidTypeError, r"seed\[1\]"),
    ],
)
def test_bad_seeds(seed, error, text):
    with pytest.raises(error, match=text):
        _seeding.Seeding(3).seeds(seed, never)


def test_reset_mask():
    assert _seeding.reset_mask(None, 2) is None and _seeding.reset_mask({}, 2) is None
    mask = _seeding.reset_mask({"reset_mask": np.array([True, False])}, 2)
    assert mask.tolist() == [True, False]
    with pytest.raises(clutch_env.InvalidTypeError, match="reset_mask"):
        _seeding.reset_mask({"reset_mask": [True, False]}, 2)
    with pytest.raises(clutch_env.InvalidTypeError, match="dtype bool"):
        _seeding.reset_mask({"reset_mask": np.array([1, 0])}, 2)
    with pytest.raises(clutch_env.InvalidInputError, match="shape"):
        _seeding.reset_mask({"reset_mask": np.array([True])}, 2)
    with pytest.raises(clutch_env.InvalidInputError, match="selects no env"):
        _seeding.reset_mask({"reset_mask": np.array([False, False])}, 2)
    with pytest.raises(clutch_env.InvalidInputError, match="difficulty"):
        _seeding.reset_mask({"difficulty": 1}, 2)


def test_none_in_a_seed_list_keeps_the_stream_once_seeded(short_options):
    a = clutch_env.ClutchVectorEnv(3, **short_options)
    b = clutch_env.ClutchVectorEnv(3, **short_options)
    a.reset(seed=3)
    b.reset(seed=3)
    oa, _ = a.reset(seed=[4, None, 6])
    ob, _ = b.reset()  # env 1 goes on with its stream in both
    fresh = clutch_env.ClutchVectorEnv(3, **short_options).reset(seed=[4, 5, 6])[0]
    assert_same(oa[1], ob[1])
    assert_same(oa[[0, 2]], fresh[[0, 2]])


def test_none_in_a_seed_list_draws_from_the_generator_until_seeded(short_options):
    envs = [clutch_env.ClutchVectorEnv(3, **short_options) for _ in range(3)]
    envs[0].np_random = np.random.default_rng(11)
    envs[1].np_random = np.random.default_rng(11)
    envs[2].np_random = np.random.default_rng(12)
    obs = [e.reset(seed=[4, None, 6])[0] for e in envs]
    assert_same(obs[0], obs[1])
    assert not np.array_equal(obs[0][1], obs[2][1])  # drawn, not the construction stream
    assert_same(obs[0][[0, 2]], obs[2][[0, 2]])


def test_sb3_env_method_reset_follows_the_same_rules(short_options):
    env = ClutchVecEnv(3, **short_options)
    env.seed(5)
    env.reset()
    local = clutch_env.ClutchVectorEnv(3, **short_options)
    local.reset(seed=[5, 6, 7])
    assert_same(env.env_method("reset", seed=9, indices=[0, 2])[1][0],
                local.reset(seed=[9, None, 10], options={"reset_mask": np.array([True, False, True])})[0][2])


@pytest.mark.parametrize("autoreset", ["next_step", "same_step"])
def test_a_step_has_a_summary_exactly_when_an_episode_ended(autoreset):
    """The fronts read "an episode ended" from the info's keys (``_infos.ended``), not from
    the done masks: the native step must add ``summary`` and ``final_obs`` exactly then."""
    from clutch_env import _infos

    native = _native.VecEnv(json.dumps({"time_limit": 0.03, "autoreset": autoreset}), 3)
    native.reset_each([1, 2, 3])
    ended_steps = 0
    for k in range(100):
        # Episodes end at the 30 ms time limit or earlier (a closing clutch): few steps end any.
        a = np.array([-1.0, 0.3 * (k % 3) - 0.5, 1.0], np.float32)
        _, _, terminated, truncated, info = native.step(a)
        done = terminated | truncated
        assert _infos.ended(info) == bool(done.any()) == ("final_obs" in info), k
        step_done, step_ended = _infos.step_ends(info, terminated, truncated)
        assert np.array_equal(step_done, done) and step_ended == bool(done.any())
        ended_steps += _infos.ended(info)
    assert 0 < ended_steps < 100
