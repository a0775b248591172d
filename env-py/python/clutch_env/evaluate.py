"""``python -m clutch_env evaluate``: compare policies on a fixed, seeded held-out set.

With ``--task T`` (``upshift``, ``downshift``, ``launch``) the set is the task's nominal plant
and ``--limit`` plants (default 100) drawn from the task's randomisation with
``--heldout-seed`` (777; the tuner's training plants use seed 0), plus each of ``--families``
(held-out scenario families, each reported separately). Without ``--task`` it is the paper
task's ``clutch_env/scenarios/heldout.json`` (written by ``clutch-sim scenarios --n 100 --seed
777``: the nominal plant and 100 plants drawn from the nominal ranges). Every policy meets
exactly these plants (the environment's ``fixed_plants`` option), and the baselines keep their
model of the *nominal* plant.

Policies:

- the native baselines of ``clutch_env.BASELINES`` (``backstepping``, ``ramp``, ``pi``,
  ``slip_control``; residual mode with a zero action): ``NAME`` for the paper's settings,
  ``NAME:tuned`` for the shipped tuned ones (``python -m clutch_env tune``; with ``--task``);
- your own controller, ``module:Class`` or ``path/to/file.py:Class`` (the interface:
  :mod:`clutch_env.controller`; from Python, the class or a factory itself, :func:`evaluate`);
- a training run directory / ``model.zip`` written by ``train`` (its ``run.json`` gives the
  environment options it was trained with).

**Engagement cost** ``J`` (lower is better): the core's one cost of every tool (the episode
summary's ``cost``, docs/MODEL.md §3.5): slip time, jerk above the 10 m/s³ comfort bound
(peak and RMS), lurch, shuffle, coil-current variation, non-monotone clamp-load travel,
limiter time and a charge for a failed engagement, so that no episode is dropped.
**Failed engagement**: an episode that does not end in a held, settled lock-up: stall,
over-pressure, non-finite state, or no lock-up within the time limit.
Runs of one training configuration (algorithm, backend, action mode, observation history, base
controller and every hyperparameter that differs from the shipped entry:
:func:`clutch_env.policy.run_group`)
are grouped as seeds.

Outputs in ``--out``: ``results.md`` and ``results.csv`` (per policy and set: ``clutch-sim
compare``'s report, i.e. success and failure rates and mean / median / p95 of J and of every
metric the episode record shows, one implementation for both; then mean J with its 95 % BCa
interval and the normalised score), ``seeds.md`` (seeds
and paired differences to the best tuned baseline), ``headroom.md`` (with ``--task``: the
headroom each policy closes against the task's oracle file, :mod:`clutch_env.oracle`),
``episodes.csv`` (every episode),
``nominal_trajectories.png`` (clamp load, bearing position and speeds of each policy on the
nominal plant, like the paper's Figs. 7-8) and ``distributions.png`` (metric distributions
over the randomised plants).
"""

from __future__ import annotations

import argparse
import csv
import math
import os
from typing import Any

import numpy as np

from . import _extras, _options, _progress, oracle, stats, tune
from ._infos import COST_TERMS
from ._native import BASELINES, REPORT_ROWS, Report, report_table
# The held-out sets and the policies live in their own modules (which train, the oracle and
# the demo import without the report); their names stay importable from here too.
from .heldout import FAMILIES, family_options, load_family, load_scenarios, task_scenarios  # noqa: F401
from .policy import Policy, run_group  # noqa: F401

#: The report's rows, ``(key, label)``: the engagement cost J, then every metric the episode
#: record shows, in its report unit (``_native.REPORT_ROWS``, clutch-sim compare's rows).
METRICS = tuple((key, label) for key, label, _, _ in REPORT_ROWS)
TRACE = ("t", "n_c", "x_c1", "omega_e", "omega_c2")


def run_policy(
    policy: Policy, scenarios: list[dict[str, Any]], task: str | None = None, env: dict[str, Any] | None = None
) -> tuple[list[dict[str, Any]], dict[str, np.ndarray]]:
    """One episode per scenario; returns the episodes and the nominal plant's trajectory."""
    plants = [s["params"] for s in scenarios]
    venv = policy.make_env(plants, task, env)
    from .sb3 import native_batch  # SB3 is the train extra's: loaded with the env

    native = native_batch(venv)
    obs = venv.reset()
    episodes: list[dict[str, Any] | None] = [None] * len(plants)
    trace = {k: [] for k in (*TRACE, "n_cd")}

    def record() -> None:
        cols = native.plant_columns(TRACE)
        for j, k in enumerate(TRACE):
            trace[k].append(float(cols[j, 0]))  # (len(names), num_envs)
        trace["n_cd"].append(float(native.clamp_load_refs()[0]))

    nominal_open = True
    record()
    starts = np.ones(len(plants), dtype=bool)
    while any(e is None for e in episodes):
        obs, _, dones, infos = venv.step(policy.act(obs, starts))
        starts = np.asarray(dones, dtype=bool)
        if nominal_open:
            if dones[0]:
                # The env has already reset: take the terminal state from the episode's info.
                nominal_open = False
            else:
                record()
        for i, done in enumerate(dones):
            if done and episodes[i] is None:
                d = infos[i]
                ep = {
                    "policy": policy.name,
                    "scenario": scenarios[i]["name"],
                    "randomized": scenarios[i]["randomized"],
                    "family": "",
                    "success": bool(d["success"]),
                    "failure": d["failure"],
                    # Each report row in its unit (NaN: the episode has none); the cost is
                    # env-core's (failures charged), never recomputed here.
                    **{key: d.get(column, math.nan) / scale for key, _, column, scale in REPORT_ROWS},
                    **{k: d[k] for k in COST_TERMS},
                    "episode_return": d["episode_return"],
                }
                episodes[i] = ep
    venv.close()
    return [e for e in episodes if e is not None], {k: np.asarray(v) for k, v in trace.items()}


def mean_cost(policy: Policy, scenarios: list[dict[str, Any]], task: str | None = None) -> tuple[float, float]:
    """Mean cost J and success rate of ``policy``, one episode per scenario (of ``task``)."""
    episodes, _ = run_policy(policy, scenarios, task)
    return (sum(e["cost"] for e in episodes) / len(episodes), sum(e["success"] for e in episodes) / len(episodes))


def cost_interval(episodes: list[dict[str, Any]]) -> stats.Interval | None:
    """Mean cost with its 95 % BCa bootstrap interval over the plants (seeded: reproducible)."""
    costs = [e["cost"] for e in episodes]
    if len(costs) < 3 or len(set(costs)) < 2:
        return None
    return stats.bootstrap_ci(costs, seed=0)


#: Smallest gap between the ramp's mean cost and the best tuned baseline's, relative to the
#: latter, for which the normalised score is defined: below it the scale's denominator is
#: noise and the scores run into the thousands (the downshift's sensor-noise family).
SCORE_MIN_GAP = 0.1


def normalised_scores(per_policy: dict[str, dict[str, Any]]) -> dict[str, float]:
    """Score per policy: 0 = the open-loop ramp, 100 = the best tuned classical baseline (the
    best classical row if none is tuned), from the mean costs: ``100·(J_ramp − J)/(J_ramp − J_best)``.
    Empty (no score) when the ramp is not worse than the best baseline by at least
    ``SCORE_MIN_GAP`` of its cost: the set does not separate the two anchors."""
    ramp = next((n for n in per_policy if n.split(" ")[0] == "ramp"), None)
    classical = [n for n in per_policy if n.split(" ")[0] in BASELINES and n.split(" ")[0] != "ramp"]
    tuned = [n for n in classical if n.endswith("(tuned)")] or classical
    if ramp is None or not tuned:
        return {}
    j = {n: per_policy[n]["cost"][0] for n in per_policy if per_policy[n]["cost"]}
    best = min(j[n] for n in tuned)
    if j[ramp] - best < SCORE_MIN_GAP * abs(best):
        return {}
    return {n: 100.0 * (j[ramp] - v) / (j[ramp] - best) for n, v in j.items()}


def _randomised_costs(episodes: list[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """Policy → held-out scenario → cost, over the randomised plants (families left out)."""
    by_policy: dict[str, dict[str, float]] = {}
    for e in episodes:
        if e["randomized"] and not e.get("family"):
            by_policy.setdefault(e["policy"], {})[e["scenario"]] = e["cost"]
    return by_policy


def _seeded_groups(groups: dict[str, str]) -> dict[str, list[str]]:
    """Training configuration → its runs (``groups``: run label → configuration), for the
    configurations with at least two runs (seeds)."""
    members: dict[str, list[str]] = {}
    for name, group in groups.items():
        members.setdefault(group, []).append(name)
    return {g: m for g, m in members.items() if len(m) >= 2}


def seed_table(episodes: list[dict[str, Any]], groups: dict[str, str], compared: tuple[str, ...] = ()) -> str:
    """Markdown: per training configuration (``groups``: run label → configuration) with at
    least 2 runs (seeds), the mean cost over the randomised plants as the mean over seeds with a
    Student-t 95 % interval, and the paired difference (plant by plant, the seeds' mean) to the
    best tuned classical baseline with a paired bootstrap 95 % interval; then every other tuned
    classical baseline's and every ``compared`` policy's (the Python controllers) paired
    difference to the best. Empty when there is none of them."""
    by_policy = _randomised_costs(episodes)
    classical = [n for n in by_policy if n not in groups and n not in compared and n.split(" ")[0] != "ramp"]
    tuned = [n for n in classical if n.endswith("(tuned)")] or classical
    members = _seeded_groups(groups)
    if not tuned:
        return ""
    best = min(tuned, key=lambda n: float(np.mean(list(by_policy[n].values()))))
    others = [n for n in tuned if n != best and n.endswith("(tuned)")] + [n for n in compared if n in by_policy]
    plants = sorted(by_policy[best])
    if (not members and not others) or len(plants) < 2:
        return ""  # a paired interval over plants needs two plants at least (e.g. --limit 1)
    reference = [by_policy[best][p] for p in plants]
    lines = []
    if members:
        lines += [f"Mean J over seeds (Student-t 95 % CI) and paired difference to {best} (plants resampled, "
                  "paired bootstrap 95 % CI; negative = better than it).\n",
                  f"| configuration | seeds | mean J [95 % CI] | ΔJ vs {best} [95 % CI] |", "|---|---|---|---|"]
        for group, names in sorted(members.items()):
            per_seed = [float(np.mean([by_policy[n][p] for p in plants])) for n in names]
            over_seeds = [float(np.mean([by_policy[n][p] for n in names])) for p in plants]
            diff = stats.paired_difference(over_seeds, reference, seed=0)
            lines.append(f"| {group} | {len(names)} | {stats.mean_ci(per_seed)} | {diff} |")
    if others:
        lines += (["\n"] if lines else []) + [
            f"The other {'policies' if compared else 'tuned classical baselines'} against {best} (mean J over the "
            "plants, paired bootstrap 95 % CI of the difference; negative = better than it).\n",
            f"| {'policy' if compared else 'baseline'} | mean J | ΔJ vs {best} [95 % CI] |", "|---|---|---|"]
        for name in others:
            costs = [by_policy[name][p] for p in plants]
            diff = stats.paired_difference(costs, reference, seed=0)
            lines.append(f"| {name} | {np.mean(costs):.4g} | {diff} |")
    return "\n".join(lines) + "\n"


def headroom_table(episodes: list[dict[str, Any]], record: dict[str, Any], groups: dict[str, str]) -> str:
    """Markdown: for every policy (and every training configuration with several seeds, their
    mean per plant) the **headroom closed** on the held-out plants of the oracle ``record``
    (:mod:`clutch_env.oracle`): ``(J_base − J_policy) / (J_base − J_oracle)`` with a paired
    bootstrap 95 % interval, beside ΔJ to the base; the base is the oracle's (its ``J_base``).
    Empty when the evaluation shares fewer than two randomised plants with the record."""
    oracle_rows = {r["scenario"]: r for r in record["results"] if r["randomized"]}
    by_policy = _randomised_costs(episodes)
    plants = sorted(set(oracle_rows).intersection(*[set(v) for v in by_policy.values()])) if by_policy else []
    if len(plants) < 2:
        return ""
    base = [oracle_rows[p]["j_base"] for p in plants]
    bound = [oracle_rows[p]["j_oracle"] for p in plants]
    rows = {name: [costs[p] for p in plants] for name, costs in by_policy.items()}
    for group, names in _seeded_groups({n: g for n, g in groups.items() if n in rows}).items():
        rows[f"{group} (mean of {len(names)} seeds)"] = [float(np.mean([rows[n][k] for n in names]))
                                                         for k in range(len(plants))]
    budget = record["budget"]
    lines = [
        f"Headroom closed on {len(plants)} held-out plants: (J_base − J) / (J_base − J_oracle), paired bootstrap "
        f"95 % CI; base {record['base'] or 'none (direct profile)'}, mean J_base {np.mean(base):.4g}, mean "
        f"J_oracle {np.mean(bound):.4g} (headroom {100 * (1 - np.mean(bound) / np.mean(base)):.1f} %; "
        f"{budget['optimizer']}, {budget['knots']} knots, {budget['episodes_per_plant']} episodes per plant).\n",
        "| policy | mean J | ΔJ vs base [95 % CI] | headroom closed [95 % CI] |", "|---|---|---|---|",
    ]
    for name, costs in rows.items():
        diff = stats.paired_difference(costs, base, seed=0)
        closed = stats.headroom_closed(base, costs, bound, seed=0)
        pct = f"{100 * closed.estimate:.1f} % [{100 * closed.low:.1f}, {100 * closed.high:.1f}]"
        lines.append(f"| {name} | {np.mean(costs):.4g} | {diff} | {pct} |")
    # The oracle as a third anchor of the normalised score, on these plants.
    means = {name: {"cost": (float(np.mean(costs)),)} for name, costs in rows.items()}
    score = normalised_scores({**means, "oracle": {"cost": (float(np.mean(bound)),)}}).get("oracle")
    if score is not None:
        lines.append(f"\nOn the normalised score of these plants (0 = the ramp, 100 = the best tuned classical "
                     f"baseline) the oracle scores {score:.1f}.")
    return "\n".join(lines) + "\n"


def summarize(episodes: list[dict[str, Any]]) -> dict[str, Any]:
    """clutch-sim's report of ``episodes`` (``report``: :class:`clutch_env._native.Report`; its
    success rate and, per row of :data:`METRICS`, ``(mean, median, p95)`` over the episodes with
    a finite value, ``None`` without one) and the cost's 95 % interval (``cost_ci``)."""
    report = Report([e["success"] for e in episodes], [e["failure"] != "none" for e in episodes],
                    [[e[key] for e in episodes] for key, _ in METRICS])
    out: dict[str, Any] = {"episodes": report.episodes, "success_rate": report.success_rate, "report": report,
                           "cost_ci": cost_interval(episodes)}
    for (key, _), (_, d) in zip(METRICS, report.metrics):
        out[key] = None if d is None else d[1:]
    return out


def write_tables(results: dict[str, dict[str, dict[str, Any]]], out: str) -> None:
    """``results.md`` and ``results.csv`` from ``results[set][policy]``."""
    lines = []
    rows = []
    for set_name, per_policy in results.items():
        names = list(per_policy)
        ranked = sorted(names, key=lambda n: (per_policy[n]["cost"] or (math.inf,))[0])
        lines.append(f"### {set_name}\n")
        # clutch-sim compare's table, then evaluate's rows.
        lines.append(report_table([(n, per_policy[n]["report"]) for n in names]).rstrip("\n"))
        ci = [per_policy[n]["cost_ci"] for n in names]
        lines.append("| J mean [95 % CI] | " + " | ".join("–" if c is None else str(c) for c in ci) + " |")
        scores = normalised_scores(per_policy)
        if scores:
            lines.append("| normalised score | " + " | ".join(f"{scores[n]:.1f}" for n in names) + " |")
        elif any(n.split(" ")[0] == "ramp" for n in names):
            lines.append("| normalised score | " + " | ".join("–" for _ in names) + " |")
            lines.append(f"\n(No normalised score: the ramp is within {100 * SCORE_MIN_GAP:.0f} % of the best "
                         "baseline's mean J on this set, so the scale is undefined; read J.)\n")
        lines.append(f"\nRanking (mean J, failures charged): {' < '.join(ranked)}\n")
        for n in names:
            s = per_policy[n]
            rows.append({"set": set_name, "policy": n, "metric": "success_rate", "mean": s["success_rate"], "median": "", "p95": ""})
            if s["cost_ci"] is not None:
                rows.append({"set": set_name, "policy": n, "metric": "cost_ci95", "mean": s["cost_ci"].estimate,
                             "median": s["cost_ci"].low, "p95": s["cost_ci"].high})
            scores = normalised_scores(per_policy)
            if n in scores:
                rows.append({"set": set_name, "policy": n, "metric": "normalised_score", "mean": scores[n], "median": "", "p95": ""})
            for key, _ in METRICS:
                v = s[key]
                rows.append({"set": set_name, "policy": n, "metric": key, "mean": v[0] if v else "", "median": v[1] if v else "", "p95": v[2] if v else ""})
    with open(os.path.join(out, "results.md"), "w") as f:
        f.write("Cells: mean / median / p95.\n\n" + "\n".join(lines))
    with open(os.path.join(out, "results.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["set", "policy", "metric", "mean", "median", "p95"])
        w.writeheader()
        w.writerows(rows)


def write_plots(traces: dict[str, dict[str, np.ndarray]], episodes: list[dict[str, Any]], out: str) -> None:
    """The nominal trajectories and the metric distributions."""
    matplotlib = _extras.require("matplotlib", "train", "evaluate's plots")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(8, 8))
    for name, tr in traces.items():
        line = ax[0].plot(tr["t"], tr["n_c"] / 1e3, label=name)[0]
        if np.isfinite(tr["n_cd"]).any():
            ax[0].plot(tr["t"], tr["n_cd"] / 1e3, "--", color=line.get_color(), alpha=0.6, label=f"{name} $n_{{cd}}$")
        ax[1].plot(tr["t"], tr["x_c1"] * 1e3, color=line.get_color(), label=name)
        ax[2].plot(tr["t"], tr["omega_e"], color=line.get_color(), label=f"{name} $\\omega_e$")
        ax[2].plot(tr["t"], tr["omega_c2"], ":", color=line.get_color())
    ax[0].set_ylabel("clamp load [kN]")
    ax[1].set_ylabel("bearing $x_{c1}$ [mm]")
    ax[2].set_ylabel("speed [rad/s] (dotted: disc)")
    ax[2].set_xlabel("t [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=7, loc="best")
    ax[0].set_title("nominal plant")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "nominal_trajectories.png"), dpi=110)
    plt.close(fig)

    randomized = [e for e in episodes if e["randomized"] and not e.get("family")]
    names = list(dict.fromkeys(e["policy"] for e in randomized))
    keys = [k for k in METRICS if k[0] != "lurch"]
    fig, axes = plt.subplots(2, (len(keys) + 1) // 2, figsize=(14, 7))
    for a, (key, label) in zip(axes.flat, keys):
        data = [np.array([e[key] for e in randomized if e["policy"] == n and np.isfinite(e[key])]) for n in names]
        a.boxplot([d if len(d) else [np.nan] for d in data], tick_labels=names, showfliers=True)
        a.set_title(label, fontsize=9)
        a.tick_params(axis="x", labelrotation=30, labelsize=7)
        a.grid(True, alpha=0.3)
    fig.suptitle("randomised held-out plants")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "distributions.png"), dpi=110)
    plt.close(fig)


def evaluate(
    policies: list[Any],
    *,
    task: str | None = None,
    limit: int | None = None,
    heldout_seed: int = 777,
    families: list[str] | tuple[str, ...] = (),
    scenarios: str | None = None,
    out: str = "results",
    progress: bool = False,
    oracle: str | None = None,
) -> str:
    """Scores ``policies`` (the command line's names, ``module:Class`` targets, controller
    classes or factories, run directories) on the held-out set of ``task`` (the paper task's
    shipped set without one) and on each family; writes every output into ``out`` and returns
    the report (``results.md``, then ``seeds.md`` when there is one). ``progress``: a bar with
    the best mean J so far (drawn when stdout is a terminal)."""
    os.makedirs(out, exist_ok=True)
    families = list(families or [])
    if families and task is None:
        raise _options.invalid_input("families", "scenario families need --task")
    if task is None:
        held_out = load_scenarios(scenarios, limit)
    else:
        held_out = task_scenarios(task, limit or 100, heldout_seed)
    all_eps: list[dict[str, Any]] = []
    traces: dict[str, dict[str, np.ndarray]] = {}
    groups: dict[str, str] = {}
    controllers: list[str] = []
    results: dict[str, dict[str, Any]] = {"nominal plant": {}, "randomised plants": {}}
    with _progress.bar(len(policies) * (1 + len(families)), "evaluate", progress, label="best mean J") as bar:
        for spec in policies:
            policy = Policy(spec, task)
            if policy.name in traces:
                raise _options.invalid_input("policies", f"{spec}: a second policy labelled {policy.name!r} "
                                             "(labels come from the run directory's or class's name: rename one)")
            if policy.group is not None:
                groups[policy.name] = policy.group
            if policy.controller is not None:
                controllers.append(policy.name)
            eps, trace = run_policy(policy, held_out, task)
            all_eps.extend(eps)
            traces[policy.name] = trace
            results["nominal plant"][policy.name] = summarize([e for e in eps if not e["randomized"]])
            results["randomised plants"][policy.name] = summarize([e for e in eps if e["randomized"]])
            bar.update(value=_mean_cost(results["randomised plants"][policy.name]), note=policy.name)
        for family in families:
            plant, env = family_options(family)
            fam_scenarios = task_scenarios(task, limit or 100, heldout_seed, plant)[1:]
            key = f"family: {family}"
            results[key] = {}
            for spec in policies:
                policy = Policy(spec, task)
                eps, _ = run_policy(policy, fam_scenarios, task, env)
                for e in eps:
                    e["family"] = family
                all_eps.extend(eps)
                results[key][policy.name] = summarize(eps)
                bar.update()
    return write_outputs(results, all_eps, traces, groups, out, tuple(controllers), oracle_record(task, oracle))


def oracle_record(task: str | None, path: str | None = None) -> dict[str, Any] | None:
    """The oracle bound of ``task``'s held-out plants: ``path`` or the shipped file (``None``
    without a task or a file)."""
    if task is None:
        return None
    return oracle.load(task, path)


def _mean_cost(summary: dict[str, Any]) -> float | None:
    return summary["cost"][0] if summary.get("cost") else None


def write_outputs(results: dict[str, dict[str, Any]], episodes: list[dict[str, Any]],
                  traces: dict[str, dict[str, np.ndarray]], groups: dict[str, str], out: str,
                  compared: tuple[str, ...] = (), oracle: dict[str, Any] | None = None) -> str:
    """Every output file of an evaluation into ``out``; returns the printed report (``compared``:
    policies that ``seeds.md`` pairs with the best tuned baseline besides the tuned ones)."""
    write_tables(results, out)
    with open(os.path.join(out, "episodes.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(episodes[0]))
        w.writeheader()
        w.writerows(episodes)
    write_plots(traces, episodes, out)
    seeds = seed_table(episodes, groups, compared)
    if seeds:
        with open(os.path.join(out, "seeds.md"), "w") as f:
            f.write(seeds)
    headroom = headroom_table(episodes, oracle, groups) if oracle is not None else ""
    if headroom:
        with open(os.path.join(out, "headroom.md"), "w") as f:
            f.write(headroom)
    with open(os.path.join(out, "results.md")) as f:
        return f.read() + ("\n" + seeds if seeds else "") + ("\n" + headroom if headroom else "")


def main(args: argparse.Namespace) -> None:
    """Runs the evaluation, writes every output and prints the report."""
    print(evaluate(args.policies, task=args.task, limit=args.limit, heldout_seed=args.heldout_seed,
                   families=args.families or [], scenarios=args.scenarios, out=args.out,
                   progress=args.progress_bar, oracle=args.oracle))


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The command line of ``evaluate``."""
    p.add_argument("policies", nargs="+", help=f"{', '.join(BASELINES)} (with --task: NAME for the paper's "
                   "settings, NAME:tuned for the shipped tuned ones), your controller as module:Class or "
                   "file.py:Class (clutch_env.controller), or run directories / model.zip")
    p.add_argument("--task", default=None, choices=tune.TASKS,
                   help="evaluate on this task: its nominal plant and --limit plants drawn from its randomisation")
    p.add_argument("--heldout-seed", type=int, default=777, help="seed of the task's held-out plants (tuning uses 0)")
    p.add_argument("--families", nargs="*", default=None, choices=FAMILIES, metavar="FAMILY",
                   help=f"also run these held-out scenario families (with --task): {', '.join(FAMILIES)}")
    p.add_argument("--scenarios", default=None, help="scenario file (default: the shipped held-out set)")
    p.add_argument("--limit", type=int, default=None, help="use only this many randomised plants")
    p.add_argument("--out", default="results", help="output directory")
    p.add_argument("--oracle", default=None, help="oracle file of the task (python -m clutch_env oracle; "
                   "default: the shipped clutch_env/oracle/<task>.json): the headroom each policy closes")
    _progress.add_argument(p)
