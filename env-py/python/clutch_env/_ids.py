"""The registered Gymnasium ids' prose, in one declared place: each id's description and
version history (everything else its page shows is read from the code: the id's options in
:data:`clutch_env.TASKS`, the task preset, ``default_options()`` and the native spaces).

``make docs`` writes one page per id of :data:`clutch_env.TASKS` from this table
(``docs/envs/<id>.md``, :func:`clutch_env._docs.env_page`); tests/python/test_docs_ids.py fails
when a registered id has no entry here or no page, or when a page disagrees with the code.

Adding an id: its options in ``clutch_env.TASKS``, an entry here (``summary``: one line for the
table of ids; ``description``: what it models and who it is for; ``history``: the id's versions,
newest first, each what changed in its behaviour), then ``make docs``. A change of an id's
behaviour (dynamics, reward, episode end, spaces, defaults) registers a new version of it, as
Gymnasium does, and says so in both versions' histories and in CHANGELOG.md.
"""

from __future__ import annotations

from . import _native

#: The changes of 2026-12-15/23 that changed every id's dynamics or reward without a new
#: version (before the versioning rule above).
_UNVERSIONED = (
    "Changed in place before the versioning rule (2026-12-15/23; CHANGELOG.md): the reward became "
    "the engagement cost J spread over the episode (return = −J); lining heat, wear, cold-oil "
    "(Walther) viscosity and the friction slope joined the plant; the driveline steps multi-rate "
    "and a settled actuation chain is held (numerics.settle_tolerance). Results of agents "
    "trained before a change are not comparable with later ones."
)

#: id -> {"summary", "description", "history"}.
IDS: dict[str, dict[str, object]] = {
    "ClutchEngagement-v1": {
        "summary": "the paper's engagement, residual action over backstepping, randomised plants, 5 ms steps",
        "description": (
            "The last phase of a gearshift as the paper models it: the new gear is engaged, the clutch "
            "open, engine and disc at different speeds, the engine torque held (no torque "
            "intervention). The agent corrects the coil current of the paper's backstepping "
            "controller (the residual action) every 5 ms, on plants drawn from the nominal ranges. "
            "The default id (`clutch_env.ENV_ID`) and the one the tutorial trains on."
        ),
        "history": [
            ("v1", "2026-12-15: residual action over backstepping, `action_repeat=5`, `randomization=\"nominal\"`, "
                   "`is_success` in the final info. " + _UNVERSIONED),
        ],
    },
    "ClutchEngagementDirect-v1": {
        "summary": "as ClutchEngagement-v1 with the direct coil-current action",
        "description": (
            "ClutchEngagement-v1 with the direct action: the agent commands the coil current itself "
            "(0-1.5 A over the action range). Harder: only actions below about −0.4 let the clutch "
            "close, so a fresh policy's noise around 0 keeps it open."
        ),
        "history": [
            ("v1", "2026-12-15: first version (direct action, `action_repeat=5`, nominal ranges). " + _UNVERSIONED),
        ],
    },
    "ClutchEngagementPaper-v0": {
        "summary": "the paper-faithful task: the core's defaults (direct action, 1 ms steps, nominal plant)",
        "description": (
            "The paper-faithful settings, the core's defaults: direct coil-current action every 1 ms "
            "on the nominal plant only (no randomisation). For reproducing the paper's figures "
            "and for controllers written against its model, not for training."
        ),
        "history": [
            ("v0", "2026-12-15: the core's defaults, as ClutchEngagement-v0 was. " + _UNVERSIONED),
        ],
    },
    "ClutchEngagement-v0": {
        "summary": "the first id, kept: the same task as ClutchEngagementPaper-v0 (Gymnasium notes that v1 exists)",
        "description": (
            "The first registered id, kept so that old code runs: the same task as "
            "ClutchEngagementPaper-v0 (the core's defaults). Gymnasium warns that "
            "ClutchEngagement-v1 exists; use ClutchEngagementPaper-v0 for this task."
        ),
        "history": [
            ("v1", "2026-12-15: ClutchEngagement-v1 became the default id (residual action, 5 ms, randomised)."),
            ("v0", "2026-12-13: initial version (the core's defaults). " + _UNVERSIONED),
        ],
    },
    "ClutchUpshift-v0": {
        "summary": "a power-on upshift: map engine with the TCU's torque management, residual action, 5 ms steps",
        "description": (
            "An upshift from gear k−1 to k: both speeds follow from the vehicle speed and the two "
            "ratios, the engine runs on its map (full-load curve, drag, torque response, rev "
            "limiter, idle governor) under the TCU's torque management (cut before the "
            "engagement, a synchronising request while slipping, restoration after lock-up), the "
            "driver's demand is 30-100 %. The agent corrects the paper's backstepping current "
            "(residual action) every 5 ms, on plants drawn from the task's ranges. The realistic "
            "gearshift of the benchmark (`make demo`)."
        ),
        "history": [
            ("v1", "2026-12-24: ClutchUpshift-v1 (over tuned slip control at 0.05 A per unit action); "
                   "this id is kept and Gymnasium notes that v1 exists."),
            ("v0", "2026-12-15: first version (task `upshift`, residual over backstepping, `action_repeat=5`, "
                   "`randomization=\"task\"`). " + _UNVERSIONED),
        ],
    },
    "ClutchDownshift-v0": {
        "summary": "a downshift (the disc is faster), power-on or coasting, residual action, 5 ms steps",
        "description": (
            "A downshift from gear k+1 to k: the disc turns faster than the engine, which the "
            "clutch must pull up; power-on or coasting (driver off the pedal, 30 % of the draws). "
            "Map engine with the TCU's torque management; residual action over backstepping "
            "every 5 ms, on plants drawn from the task's ranges."
        ),
        "history": [
            ("v1", "2026-12-24: ClutchDownshift-v1 (over tuned slip control at 0.05 A per unit action); "
                   "this id is kept and Gymnasium notes that v1 exists."),
            ("v0", "2026-12-15: first version (task `downshift`, residual over backstepping, `action_repeat=5`, "
                   "`randomization=\"task\"`). " + _UNVERSIONED),
        ],
    },
    "ClutchLaunch-v0": {
        "summary": "a launch from standstill in gear 1, engine at idle, residual action, 5 ms steps",
        "description": (
            "A launch: the vehicle stands in gear 1, the engine idles, the driver's demand rises to "
            "50-100 % in 0.2 s on a 0-6 % grade. The clutch must bring the vehicle up without "
            "stalling the engine (the idle-speed limit is a failure). Residual action over "
            "backstepping every 5 ms, on plants drawn from the task's ranges; a 3.5 s time limit."
        ),
        "history": [
            ("v1", "2026-12-24: ClutchLaunch-v1 (over tuned slip control at 0.05 A per unit action); "
                   "this id is kept and Gymnasium notes that v1 exists."),
            ("v0", "2026-12-15: first version (task `launch`, residual over backstepping, `action_repeat=5`, "
                   "`randomization=\"task\"`); 2026-12-16 the launch box became feasible (demand 50-100 %, "
                   "grade 0-6 %, gear 1, 3.5 s) without a new version. " + _UNVERSIONED),
        ],
    },
    **{
        f"Clutch{task.capitalize()}-v1": {
            "summary": f"the {task} over tuned slip control (the best tuned classical controller), 0.05 A per unit action",
            "description": (
                f"The {task} of Clutch{task.capitalize()}-v0, with the residual action over the task's best tuned "
                "classical controller: slip control with its shipped tuned settings "
                f"(`clutch_env/tuned/{task}/slip_control.json`), at 0.05 A of coil current per unit action, so that "
                "the zero action scores the base and a fresh policy's Gaussian noise of std 1 (stable-baselines3's "
                "default) is ±50 mA around it: small in current, not in cost (white noise at 5 ms steps charges "
                "current variation and clamp-load travel; it doubles the gearshifts' J while it lasts, so start "
                "quieter: the shipped zoo entries do). The study's agents were trained here; a library "
                f"with unit initial noise starts better on Clutch{task.capitalize()}-v2 (the same task at 5 mA per "
                "unit action over ±10). The oracle bound of its held-out plants is `clutch_env/oracle/" + task + ".json`."
            ),
            "history": [
                ("v2", f"2026-12-24: Clutch{task.capitalize()}-v2 (5 mA per unit action over ±10 units, the same "
                       "authority); this id is kept for the study's agents and Gymnasium notes that v2 exists."),
                ("v1", "2026-12-24: the base became tuned slip control (was the paper's backstepping) and the "
                       "residual scale 0.05 A (was 0.375 A); quiet zoo entries (issue #33)."),
                ("v0", "2026-12-15: residual over the paper's backstepping at 0.375 A per unit action."),
            ],
        }
        for task in _native.VEHICLE_TASKS
    },
    **{
        f"Clutch{task.capitalize()}-v2": {
            "summary": f"the {task} over tuned slip control, 5 mA per unit action over ±10 units: for stock libraries",
            "description": (
                f"Clutch{task.capitalize()}-v1 with its action rescaled: 5 mA of coil current per unit action "
                "over a box of ±10 units, the same ±50 mA of authority around tuned slip control "
                f"(`clutch_env/tuned/{task}/slip_control.json`). A fresh policy's Gaussian noise of std 1 "
                "(stable-baselines3's default) is then 5 mA and seldom reaches the box, so clipping the "
                "sampled action cannot hide it and the policy's mean has no reason to leave the base: stock "
                "SB3 PPO ends at or below the base here on every vehicle task, where on the upshift's v1 it "
                "ends above (BENCHMARKS.md). The id to start a library with unit initial noise on; an action "
                "of 10 here is an action of 1 of the v1 id, whose plants and base it shares (the study's "
                "agents were trained on v1). The oracle bound of its held-out plants is "
                f"`clutch_env/oracle/{task}.json`."
            ),
            "history": [
                ("v2", "2026-12-24: the residual action at 5 mA per unit over ±10 units (`action_bound`; was 50 mA "
                       "over ±1), so that unit noise is small and unclipped (issue #33, point 4)."),
                ("v1", "2026-12-24: residual over tuned slip control at 0.05 A per unit action."),
                ("v0", "2026-12-15: residual over the paper's backstepping at 0.375 A per unit action."),
            ],
        }
        for task in _native.VEHICLE_TASKS
    },
}


def entry(env_id: str) -> dict[str, object]:
    """The entry of ``env_id``; ``KeyError`` saying where to add a missing one."""
    try:
        return IDS[str(env_id)]
    except KeyError:
        raise KeyError(
            f"{env_id} is registered (clutch_env.TASKS) but has no entry in clutch_env/_ids.py: add its "
            "summary, description and version history there, then run `make docs`"
        ) from None
