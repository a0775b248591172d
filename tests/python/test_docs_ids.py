"""One docs page per registered Gymnasium id (docs/envs/<id>.md), written by `make docs` from
the code (clutch_env._docs.env_page): every id has its prose in clutch_env/_ids.py and its
page, and every page agrees with the env that `gymnasium.make` builds."""

import os
import warnings

import gymnasium as gym
import pytest

import clutch_env
from clutch_env import _docs, _ids

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PAGES = os.path.join(ROOT, "docs", "envs")
IDS = [str(i) for i in clutch_env.TASKS]


def _page(env_id: str) -> str:
    path = os.path.join(PAGES, f"{env_id}.md")
    assert os.path.exists(path), f"{env_id} is registered but has no page {path}: run `make docs`"
    with open(path, encoding="utf-8") as f:
        return f.read()


@pytest.mark.parametrize("env_id", IDS)
def test_every_registered_id_has_its_prose(env_id):
    assert env_id in _ids.IDS, (
        f"{env_id} is registered (clutch_env.TASKS) but has no entry in env-py/python/clutch_env/_ids.py: "
        "add its summary, description and version history, then run `make docs`")
    entry = _ids.IDS[env_id]
    assert entry["summary"] and entry["description"] and entry["history"], env_id
    assert all(len(item) == 2 and item[0].startswith("v") for item in entry["history"]), env_id


def test_no_prose_or_page_of_an_unregistered_id():
    assert set(_ids.IDS) <= set(IDS), f"entries of unregistered ids in _ids.py: {set(_ids.IDS) - set(IDS)}"
    pages = {name[:-3] for name in os.listdir(PAGES) if name.endswith(".md") and name != "index.md"}
    assert pages == set(IDS), f"pages without an id: {pages - set(IDS)}; ids without a page: {set(IDS) - pages} (make docs)"


@pytest.mark.parametrize("env_id", IDS)
def test_the_page_is_the_one_make_docs_writes_from_the_code(env_id):
    assert _page(env_id) == _docs.env_page(env_id), (
        f"docs/envs/{env_id}.md disagrees with the code: run `make docs` and commit the page")


def test_the_index_lists_every_id():
    with open(os.path.join(PAGES, "index.md"), encoding="utf-8") as f:
        assert f.read() == _docs.index_page(), "docs/envs/index.md is stale: run `make docs`"


@pytest.mark.parametrize("env_id", IDS)
def test_the_page_shows_the_spaces_limits_and_ranges_of_the_env(env_id):
    """Independent of the generator: what a page must show, read from the env itself."""
    page = _page(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = gym.make(env_id)
    config = env.unwrapped.config
    assert f"`{env.action_space!r}`" in page
    assert f"`Box(low, high, {env.observation_space.shape}, float32)`" in page
    low, high = env.observation_space.low, env.observation_space.high
    for k, name in enumerate(env.unwrapped.observation_names):
        assert f"| {k} | `{name}` |" in page and f"| {low[k]:g} | {high[k]:g} |" in page, name
    assert f"time limit | {config['time_limit']:g} s" in page
    assert f"`limits.idle_speed` = {config['limits']['idle_speed']:g} rad/s" in page
    assert f"{config['lock']['slip_threshold']:g} rad/s) held for {config['lock']['hold_time']:g} s" in page
    for name, value in config["randomization"].items():
        if isinstance(value, list) and name != "gears":
            assert f"| `{name}` | {value[0]:g} | {value[1]:g} |" in page, name
        elif value is not None:
            assert f"| `{name}` |" in page, name
    for name in clutch_env.TASKS[env_id]:
        assert f"| `{name}` |" in page, name
    for version, _ in _ids.IDS[env_id]["history"]:
        assert f"- **{version}**:" in page
    env.close()


def test_every_range_and_scenario_field_is_described():
    assert set(clutch_env.task_randomization("upshift")) <= set(_docs.RANDOMIZATION_DOCS)
    assert set(clutch_env.default_options()["params"]["scenario"]) <= set(_docs.SCENARIO_DOCS)


def test_the_readme_table_names_every_id():
    with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as f:
        readme = f.read()
    for env_id in IDS:
        assert f"`{env_id}`" in readme, f"README.md's table of ids lacks {env_id}"


def test_the_docs_name_only_registered_ids():
    """A page that names an id that is not registered (the README's ClutchEngagementPaper-v1 was
    one) fails here; CHANGELOG.md may name the ones it fixed."""
    import glob
    import re

    pages = ["README.md", "env-py/README.md", *glob.glob("docs/**/*.md", root_dir=ROOT, recursive=True)]
    for page in pages:
        with open(os.path.join(ROOT, page), encoding="utf-8") as f:
            named = set(re.findall(r"\bClutch[A-Z][A-Za-z]*-v\d+\b", f.read()))
        assert named <= set(IDS), f"{page} names unregistered ids: {sorted(named - set(IDS))}"
