"""``python -m clutch_env demo`` (``make demo``): the realistic gearshift, three classical
controllers side by side.

An upshift (``task="upshift"``, the task of ``ClutchUpshift-v0``: map engine under the TCU's
torque management, speeds from the vehicle speed and the two ratios) driven by the paper's
backstepping controller, backstepping with its shipped tuned settings and tuned slip control
(the best classical controller of every task), on the task's nominal plant and on a small
randomised draw of held-out plants (``--plants``, seed 777 as ``evaluate``'s). Each runs through
the package's Gymnasium vector env (:class:`clutch_env.ClutchVectorEnv`, one Rust call per
step) with the residual action 0, i.e. the controller alone. It prints one table (engagement
cost J, engagement time, dissipated energy, peak jerk, success) and writes one plot: the
nominal plant's clamp load, slip and engine speed, and each controller's J over the draw.
"""

from __future__ import annotations

import argparse
import os
from typing import Any

import numpy as np

#: The controllers: label -> ``evaluate`` policy name (``NAME`` paper settings, ``NAME:tuned``).
CONTROLLERS = {
    "backstepping (paper)": "backstepping",
    "backstepping (tuned)": "backstepping:tuned",
    "slip control (tuned)": "slip_control:tuned",
}
#: The table's columns: final-info key, header, scale to the header's unit, format.
COLUMNS = (
    ("cost", "J [-]", 1.0, "{:.2f}"),
    ("engagement_time", "time [s]", 1.0, "{:.3f}"),
    ("dissipated_energy", "energy [kJ]", 1e-3, "{:.2f}"),
    ("peak_jerk", "peak jerk [m/s³]", 1.0, "{:.0f}"),
)
#: The plant signals traced on the nominal plant.
TRACE = ("t", "n_c", "omega_e", "omega_c2")


def options(policy: str, task: str) -> dict[str, Any]:
    """The environment options that run ``policy`` (``NAME`` or ``NAME:tuned``) alone on ``task``."""
    from . import tune

    base, _, variant = policy.partition(":")
    settings = tune.tuned_settings(task, base) if variant == "tuned" else None
    return {"task": task, "action_mode": "residual", "residual_controller": base, "residual_settings": settings,
            "action_repeat": 5, "threads": 1}


def run(policy: str, plants: list[dict[str, Any]], task: str = "upshift") -> tuple[list[dict[str, Any]], dict[str, np.ndarray]]:
    """One episode of ``policy`` on each plant (env ``k`` runs ``plants[k]``): the final infos and
    the trace of plant 0."""
    from .vector import ClutchVectorEnv

    env = ClutchVectorEnv(len(plants), fixed_plants=plants, **options(policy, task))
    env.reset(seed=0)
    batch = env._batch
    trace: dict[str, list[float]] = {k: [] for k in TRACE}
    finals: list[dict[str, Any] | None] = [None] * len(plants)
    zero = np.zeros((len(plants), 1), np.float32)

    def record() -> None:
        cols = batch.plant_columns(TRACE)
        for j, k in enumerate(TRACE):
            trace[k].append(float(cols[j, 0]))

    record()
    while any(f is None for f in finals):
        _, _, terminated, truncated, info = env.step(zero)
        ended = terminated | truncated
        if finals[0] is None and not ended[0]:
            record()
        for k in np.flatnonzero(ended):
            if finals[k] is None:
                finals[k] = {key: info[key][k] for key, _, _, _ in COLUMNS} | {"success": bool(info["success"][k])}
    env.close()
    return [f for f in finals if f is not None], {k: np.asarray(v) for k, v in trace.items()}


def table(results: dict[str, list[dict[str, Any]]], draw: int) -> str:
    """The printed table: per controller, the nominal plant and the draw's mean."""
    head = ["controller", "plants", *[h for _, h, _, _ in COLUMNS], "success"]
    rows = []
    for name, finals in results.items():
        for label, part in (("nominal", finals[:1]), (f"{draw} drawn (mean)", finals[1:])):
            cells = []
            for key, _, scale, fmt in COLUMNS:
                values = np.array([f[key] for f in part], dtype=float) * scale
                values = values[np.isfinite(values)]
                cells.append(fmt.format(values.mean()) if len(values) else "–")
            ok = sum(f["success"] for f in part)
            rows.append([name, label, *cells, f"{ok}/{len(part)}"])
    widths = [max(len(str(r[k])) for r in [head, *rows]) for k in range(len(head))]
    fmt_row = lambda r: "| " + " | ".join(str(c).ljust(w) for c, w in zip(r, widths)) + " |"  # noqa: E731
    return "\n".join([fmt_row(head), "|" + "|".join("-" * (w + 2) for w in widths) + "|", *map(fmt_row, rows)])


def plot(traces: dict[str, dict[str, np.ndarray]], results: dict[str, list[dict[str, Any]]], path: str) -> None:
    """One figure: nominal clamp load, slip and engine speed per controller; J over the draw."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(10, 6.5))
    for name, tr in traces.items():
        line = ax[0, 0].plot(tr["t"], tr["n_c"] / 1e3, label=name)[0]
        ax[0, 1].plot(tr["t"], tr["omega_e"] - tr["omega_c2"], color=line.get_color(), label=name)
        ax[1, 0].plot(tr["t"], tr["omega_e"], color=line.get_color(), label=name)
    ax[0, 0].set_ylabel("clamp load [kN]")
    ax[0, 1].set_ylabel("slip ω_e − ω_c2 [rad/s]")
    ax[1, 0].set_ylabel("engine speed ω_e [rad/s]")
    for a in (ax[0, 0], ax[0, 1], ax[1, 0]):
        a.set_xlabel("t [s]")
        a.grid(True, alpha=0.3)
    ax[0, 0].legend(fontsize=8)
    ax[0, 0].set_title("nominal upshift")
    names = list(results)
    costs = [[f["cost"] for f in results[n][1:]] for n in names]
    ax[1, 1].boxplot(costs, tick_labels=[n.replace(" (", "\n(") for n in names], showmeans=True)
    ax[1, 1].set_ylabel("engagement cost J (lower is better)")
    ax[1, 1].set_title(f"{len(costs[0])} randomised held-out plants")
    ax[1, 1].grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def demo(plants: int = 8, seed: int = 777, out: str | None = "out", task: str = "upshift") -> str:
    """Runs the comparison; writes ``out/upshift.png`` (unless ``out`` is ``None``) and returns the table."""
    from .heldout import task_scenarios

    scenarios = [s["params"] for s in task_scenarios(task, plants, seed)]
    results, traces = {}, {}
    for name, policy in CONTROLLERS.items():
        results[name], traces[name] = run(policy, scenarios, task)
    text = table(results, plants)
    if out is not None:
        os.makedirs(out, exist_ok=True)
        path = os.path.join(out, f"{task}.png")
        plot(traces, results, path)
        text += f"\n\nwrote {path}"
    return text


def main(args: argparse.Namespace) -> None:
    print(f"{args.task}: the nominal plant and {args.plants} held-out plants (seed {args.seed}), "
          "each controller alone (residual action 0) through clutch_env.ClutchVectorEnv")
    print(demo(args.plants, args.seed, args.out, args.task))


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The command line of ``demo``."""
    from .tune import TASKS

    p.add_argument("--task", default="upshift", choices=TASKS, help="the vehicle task")
    p.add_argument("--plants", type=int, default=8, help="randomised held-out plants besides the nominal one")
    p.add_argument("--seed", type=int, default=777, help="seed of the held-out draw (evaluate's)")
    p.add_argument("--out", default="out", help="directory of the plot")
