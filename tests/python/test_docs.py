"""The generated documentation shows the core's own defaults and names (it cannot drift)."""

import clutch_env
from clutch_env import _docs, _native, baselines, evaluate


def test_every_reward_weight_and_option_is_documented():
    defaults = clutch_env.default_options()
    assert set(_docs.REWARD_TERMS) == set(defaults["reward"])
    # Every option is described (the table may describe one the core does not have yet).
    assert set(defaults) <= set(_docs.OPTION_DOCS), set(defaults) - set(_docs.OPTION_DOCS)


def test_clutch_env_docstring_shows_the_defaults():
    doc = " ".join(clutch_env.ClutchEnv.__doc__.split())  # unwrapped
    defaults = clutch_env.default_options()
    for name, value in defaults["reward"].items():
        assert f"``{name}={value:g}``" in doc, name
        assert name in doc.split("## Rewards")[1].split("The weights")[0], f"{name} not in the formula"
    for name in defaults:
        assert f"- ``{name}`` (" in doc, name
    assert f"``time_limit`` (default ``{defaults['time_limit']:g}``)" in doc
    for failure in clutch_env.FAILURES:
        assert f'``"{failure}"``' in doc
    assert repr(clutch_env.ClutchEnv().action_space) in doc
    for name, unit, _label, _kind in _native.METRICS:  # the episode record's metrics
        assert f"``{name}``" + (f" [{unit}]" if unit else "") in doc, name
    # The numbers of the old, hand-written reward section are gone.
    assert "w_time" not in doc and "defaults 1, 1, 0.5, 1, 5" not in doc


def test_baseline_names_come_from_the_native_table():
    assert list(baselines.POLICIES) == list(_native.BASELINES) == list(clutch_env.BASELINES)
    for name in _native.BASELINES:
        assert evaluate.Policy(name).options == {"action_mode": "residual", "residual_controller": name}
