"""Fit the plant to a measured trace: parameter identification with CMA-ES.

``python -m clutch_env fit --data trace.csv [--free NAME,...] [--params start.toml]
--out fitted.toml [--report DIR]`` or :func:`fit` from Python.

The trace is a CSV with ``t`` [s] and ``i_c`` [A] (the coil-current command) and any subset
of the plant signals that ``clutch-sim open-loop`` writes, with the same names and SI units
(``x_c1``, ``p_2``, ``x_c2``, ``n_c``, ``omega_e``, ...). Every candidate parameter set of a
CMA-ES generation is one env of a single native batch (``fixed_plants``), driven open loop by
the trace's current (each row's ``i_c`` is the current applied over the control period that
ends at its ``t``, as ``clutch-sim open-loop`` writes it); the objective is the weighted mean squared error of the
measured signals, each normalised by its measured range. Free parameters are searched as
log-multipliers of their start values within ``[start / bound, start · bound]``.

The uncertainty of each fitted value comes from the Gauss-Newton covariance
``s²·(JᵀJ)⁻¹`` of the normalised residuals at the optimum (``J`` by central differences, all
perturbed plants in one batch): a parameter whose relative standard deviation exceeds
``identifiable_rsd`` (default 5 %), or that lies on a search bound, is reported as not pinned
down by the data.
"""

from __future__ import annotations

import argparse
import copy
import csv
import io
import json
import math
import os
import sys
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from . import _extras, _native, _options, _progress


class TraceError(_native.InvalidInputError):
    """A measured trace that cannot be used (names the column and the row)."""


#: Plausible SI ranges of measured signals: a value outside is most likely in other units.
PLAUSIBLE = {
    "t": (0.0, 3600.0),
    "i_c": (-0.5, 5.0),
    "x_v": (-0.01, 0.01),
    "x_c1": (-0.005, 0.03),
    "x_c2": (-0.005, 0.01),
    "p_1": (-1e6, 2e7),
    "p_2": (-1e6, 2e7),
    "n_c": (-1e3, 5e4),
    "f_b": (-1e3, 2e4),
    "f_m": (-100.0, 500.0),
}
SPEED_RANGE = (-3000.0, 3000.0)

#: Derived free parameters: a multiplier on every ordinate of the named tables.
TABLE_SCALES = {
    "actuator.belleville_scale": ("actuator.belleville_engage", "actuator.belleville_disengage"),
    "plate.cushion_scale": ("plate.cushion",),
}

#: Default free set per measured signal (the union over the signals of the trace).
DEFAULT_FREE = {
    "x_v": ("solenoid.force_constant", "valve.spring_rate"),
    "x_c1": ("solenoid.force_constant", "actuator.bearing_damping", "actuator.belleville_scale",
             "fluid.kinematic_viscosity"),
    "p_2": ("solenoid.force_constant", "valve.spring_rate", "fluid.kinematic_viscosity",
            "actuator.belleville_scale"),
    "x_c2": ("plate.kiss_travel",),
    "n_c": ("plate.cushion_scale", "plate.kiss_travel"),
}


def _measurable() -> tuple[str, ...]:
    """The plant signals a trace may carry (the full observation's names, from the core)."""
    return tuple(row[0] for row in _native.observation_signals("full"))


@dataclass(frozen=True)
class Trace:
    """A measured trace: time [s], coil current [A] and measured signals (SI units)."""

    t: np.ndarray
    i_c: np.ndarray
    signals: Mapping[str, np.ndarray]

    @property
    def duration(self) -> float:
        return float(self.t[-1])


def _fail(column: str, row: int | None, reason: str) -> TraceError:
    where = f"column {column!r}" + (f", row {row}" if row is not None else "")
    e = TraceError(f"{where}: {reason}")
    e.field = column
    return e


def read_trace(source: str | os.PathLike | io.TextIOBase, max_rows: int = 10_000_000) -> Trace:
    """Reads and checks a trace CSV (a UTF-8 byte-order mark is accepted). Rows are numbered
    from 1 after the header, as a spreadsheet shows them minus one."""
    if isinstance(source, (str, os.PathLike)):
        with open(source, encoding="utf-8-sig", newline="") as f:
            return read_trace(f, max_rows)
    reader = csv.reader(line for line in source if not line.lstrip().startswith("#"))
    header = [h.strip().lstrip("\ufeff") for h in next(reader, [])]
    if not header:
        raise _fail("t", None, "the file is empty (expected a header with t,i_c,...)")
    known = set(_measurable())
    for name in header:
        if name not in known and name not in ("n_cd",):
            raise _fail(name, None, f"unknown signal (known: t, i_c and {sorted(known - {'t', 'i_c'})})")
    if len(set(header)) != len(header):
        dup = next(h for h in header if header.count(h) > 1)
        raise _fail(dup, None, "appears twice in the header")
    for need in ("t", "i_c"):
        if need not in header:
            raise _fail(need, None, "missing: a trace needs t [s] and i_c [A]")
    rows: list[list[float]] = []
    for k, raw in enumerate(reader, start=1):
        if not raw or all(not c.strip() for c in raw):
            continue
        if k > max_rows:
            raise _fail("t", k, f"more than {max_rows} rows")
        if len(raw) != len(header):
            raise _fail(header[min(len(raw), len(header) - 1)], k,
                        f"has {len(raw)} fields, the header {len(header)}")
        row = []
        for name, cell in zip(header, raw):
            try:
                v = float(cell)
            except ValueError:
                raise _fail(name, k, f"{cell.strip()!r} is not a number") from None
            if not math.isfinite(v):
                raise _fail(name, k, f"{cell.strip()} is not finite")
            low, high = PLAUSIBLE.get(name, SPEED_RANGE if name.startswith("omega") else (-1e12, 1e12))
            if not low <= v <= high:
                raise _fail(name, k, f"{v} lies outside the plausible range [{low}, {high}] of "
                                     "its SI unit (another unit?)")
            row.append(v)
        rows.append(row)
    if len(rows) < 3:
        raise _fail("t", None, f"has {len(rows)} rows: at least 3 are needed")
    data = np.array(rows)
    t = data[:, header.index("t")]
    steps = np.diff(t)
    if (steps <= 0).any():
        k = int(np.flatnonzero(steps <= 0)[0]) + 2
        raise _fail("t", k, f"{t[k - 1]} does not increase (duplicated or non-monotone time)")
    signals = {n: data[:, j] for j, n in enumerate(header) if n not in ("t", "i_c", "n_cd")}
    if not signals:
        raise _fail("t", None, "no measured signal besides t and i_c")
    return Trace(t=t - t[0], i_c=data[:, header.index("i_c")], signals=signals)


# -- parameters -------------------------------------------------------------------------------


def _get(params: Mapping[str, Any], path: str) -> Any:
    node: Any = params
    for key in path.split("."):
        if not isinstance(node, Mapping) or key not in node:
            raise _options.invalid_input("free", f"{path!r} is not a parameter")
        node = node[key]
    return node


def _set(params: dict[str, Any], path: str, value: Any) -> None:
    *head, last = path.split(".")
    node = params
    for key in head:
        node = node[key]
    node[last] = value


def start_value(params: Mapping[str, Any], name: str) -> float:
    """The start value of a free parameter (1 for a table scale)."""
    if name in TABLE_SCALES:
        for table in TABLE_SCALES[name]:
            _get(params, table)
        return 1.0
    value = _get(params, name)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value <= 0:
        raise _options.invalid_input(
            "free", f"{name!r} = {value!r}: only positive scalar parameters can be fitted"
        )
    return float(value)


def with_values(params: Mapping[str, Any], values: Mapping[str, float]) -> dict[str, Any]:
    """A copy of ``params`` with the free parameters set (table scales multiply ordinates)."""
    out = copy.deepcopy(dict(params))
    for name, v in values.items():
        if name in TABLE_SCALES:
            for table in TABLE_SCALES[name]:
                t = _get(out, table)
                _set(out, table, {**t, "y": [y * v for y in t["y"]]})
        else:
            _set(out, name, float(v))
    return out


def default_free(signals: Sequence[str]) -> list[str]:
    """The default free set of a trace measuring ``signals``."""
    out: list[str] = []
    for s in signals:
        for name in DEFAULT_FREE.get(s, ()):
            if name not in out:
                out.append(name)
    if not out:
        raise _options.invalid_input(
            "free", f"no default free set for the signals {list(signals)}: give --free"
        )
    return out


def synthetic_trace(
    factors: Mapping[str, float], *, seed: int = 0, position_noise: float = 2e-5,
    position_step: float = 1e-5, pressure_noise: float = 2e3, pressure_step: float = 1e3,
) -> tuple[Trace, dict[str, float]]:
    """A Fig. 6 drive of the default plant with the free parameters of ``factors`` multiplied
    by their factors, measured as a bench would (bearing position [m] and chamber pressure
    [Pa] with Gaussian noise and quantisation): the trace and the true values. For tests,
    benchmarks and tutorials of the fit."""
    from .openloop import simulate

    base = json.loads(_native.default_config_json())["params"]
    truth = {n: start_value(base, n) * f for n, f in factors.items()}
    run = simulate("fig6", params=with_values(base, truth), initial="closed")
    rng = np.random.default_rng(seed)
    n = len(run["t"])
    x = np.round((run["x_c1"] + rng.normal(0, position_noise, n)) / position_step) * position_step
    p = np.round((run["p_2"] + rng.normal(0, pressure_noise, n)) / pressure_step) * pressure_step
    return Trace(t=run["t"], i_c=run["i_c"], signals={"x_c1": x, "p_2": p}), truth


# -- simulation ------------------------------------------------------------------------------


def simulate_batch(
    plants: Sequence[Mapping[str, Any]],
    trace: Trace,
    names: Sequence[str],
    *,
    period: float = 1e-3,
    initial: str = "closed",
    threads: int = 1,
) -> dict[str, np.ndarray]:
    """Drives every plant open loop with the trace's current in one native batch; returns,
    per name, a ``(len(plants), len(trace.t))`` array at the trace's times."""
    plants = [with_values(p, {}) for p in plants]
    for p in plants:
        p.setdefault("scenario", {})["initial_actuator"] = initial
    steps = int(round(trace.duration / period))
    config = {
        "params": plants[0],
        "fixed_plants": plants,
        "control_period": period,
        "time_limit": (steps + 1) * period,
        "observation": "full",
        "action_mode": "direct",
        "autoreset": "disabled",
        # Open loop: no lock-up ending, no stall or pressure failure ending the drive.
        "lock": {"settle_time": 1e9},
        "limits": {"idle_speed": -1e9, "max_pressure": 1e12},
        "threads": threads,
    }
    batch = _native.VecEnv(json.dumps(config), len(plants), 0, None)
    batch.reset(0, None)
    lo = np.array([p["solenoid"]["current_min"] for p in plants])
    hi = np.array([p["solenoid"]["current_max"] for p in plants])
    # A row (t, i_c) is the current applied over the period that ends at t, as
    # `clutch-sim open-loop` writes it: period k takes the current of time (k + 1)·T.
    currents = np.interp((np.arange(steps) + 1.0) * period, trace.t, trace.i_c)
    sim_t = np.arange(steps + 1) * period
    out = np.empty((len(names), len(plants), steps + 1))
    out[:, :, 0] = batch.plant_columns(list(names))
    for k in range(steps):
        # Inverse of the direct action map (env_core ActionMap).
        a = (2.0 * (currents[k] - lo) / (hi - lo) - 1.0).astype(np.float32)
        batch.step(np.clip(a, -1.0, 1.0))
        out[:, :, k + 1] = batch.plant_columns(list(names))
    return {
        n: np.array([np.interp(trace.t, sim_t, out[j, i]) for i in range(len(plants))])
        for j, n in enumerate(names)
    }


# -- the fit ---------------------------------------------------------------------------------


@dataclass
class FitResult:
    """What :func:`fit` found."""

    free: list[str]
    start: dict[str, float]
    fitted: dict[str, float]
    #: Relative standard deviation of each fitted value (Gauss-Newton; inf if singular).
    rsd: dict[str, float]
    identifiable: dict[str, bool]
    cost_start: float
    cost: float
    evaluations: int
    env_steps: int
    params: dict[str, Any]
    residuals: dict[str, dict[str, float]] = field(default_factory=dict)
    simulated: dict[str, np.ndarray] = field(default_factory=dict)


def _residuals(sim: Mapping[str, np.ndarray], trace: Trace, weights: Mapping[str, float]) -> np.ndarray:
    """Normalised residuals, ``(plants, signals × samples)``: ``√w·(sim − meas)/range``."""
    parts = []
    for name, meas in trace.signals.items():
        span = float(np.ptp(meas)) or max(abs(float(meas.mean())), 1e-12)
        parts.append(math.sqrt(weights.get(name, 1.0)) * (sim[name] - meas) / span)
    return np.concatenate(parts, axis=1)


def fit(
    trace: Trace,
    *,
    params: Mapping[str, Any] | None = None,
    free: Sequence[str] | None = None,
    weights: Mapping[str, float] | None = None,
    bound: float = 2.0,
    generations: int = 200,
    popsize: int | None = None,
    seed: int = 0,
    period: float = 1e-3,
    initial: str = "closed",
    identifiable_rsd: float = 0.05,
    threads: int = 1,
    progress: bool = False,
) -> FitResult:
    """Fits the free parameters to ``trace`` with CMA-ES (the ``cma`` package). ``progress``: a
    bar of the generations with the best cost so far (drawn when stdout is a terminal)."""
    cma = _extras.require("cma", "fit", "python -m clutch_env fit")

    base = dict(params) if params is not None else json.loads(_native.default_config_json())["params"]
    free = list(free) if free else default_free(list(trace.signals))
    if not bound > 1.0:
        raise _options.invalid_input("bound", f"{bound} must exceed 1")
    generations = _options.check_count(generations, "generations", 1, 100_000)
    weights = dict(weights or {})
    if len(free) < 2 or len(set(free)) != len(free):
        raise _options.invalid_input(
            "free", f"{free}: CMA-ES needs at least 2 distinct free parameters"
        )
    start = {name: start_value(base, name) for name in free}
    names = list(trace.signals)
    steps = int(round(trace.duration / period))
    counts = {"evaluations": 0}

    def plants_of(xs: Sequence[np.ndarray]) -> list[dict[str, Any]]:
        return [with_values(base, {n: start[n] * math.exp(v) for n, v in zip(free, x)}) for x in xs]

    def costs(xs: Sequence[np.ndarray]) -> np.ndarray:
        sim = simulate_batch(plants_of(xs), trace, names, period=period, initial=initial, threads=threads)
        counts["evaluations"] += len(xs)
        r = _residuals(sim, trace, weights)
        return np.mean(r**2, axis=1)

    half = math.log(bound)
    es = cma.CMAEvolutionStrategy(
        np.zeros(len(free)), half / 3,
        {"bounds": [-half, half], "seed": seed + 1, "popsize": popsize or 4 + int(3 * math.log(len(free))),
         "maxiter": generations, "verbose": -9, "tolfun": 1e-12, "tolx": 1e-6},
    )
    cost_start = float(costs([np.zeros(len(free))])[0])
    with _progress.bar(generations, "fit", progress, label="best cost") as bar:
        bar.update(0, value=cost_start)
        while not es.stop():
            xs = es.ask()
            values = costs(xs)
            es.tell(xs, values.tolist())
            bar.update(value=float(values.min()))
    x_best = np.asarray(es.result.xbest)

    # Gauss-Newton covariance at the optimum: central differences, all in one batch.
    h = 0.01
    probes = [x_best]
    for j in range(len(free)):
        for sign in (1.0, -1.0):
            x = x_best.copy()
            x[j] += sign * h
            probes.append(x)
    sim = simulate_batch(plants_of(probes), trace, names, period=period, initial=initial, threads=threads)
    counts["evaluations"] += len(probes)
    r = _residuals(sim, trace, weights)
    r0 = r[0]
    jac = np.stack([(r[1 + 2 * j] - r[2 + 2 * j]) / (2 * h) for j in range(len(free))], axis=1)
    dof = max(1, r0.size - len(free))
    s2 = float(r0 @ r0) / dof
    try:
        cov = s2 * np.linalg.inv(jac.T @ jac)
        rsd_log = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    except np.linalg.LinAlgError:
        rsd_log = np.full(len(free), np.inf)
    fitted = {n: start[n] * math.exp(v) for n, v in zip(free, x_best)}
    rsd = {n: float(math.expm1(s)) if math.isfinite(s) else math.inf for n, s in zip(free, rsd_log)}
    on_bound = {n: abs(v) > 0.98 * half for n, v in zip(free, x_best)}
    identifiable = {n: rsd[n] <= identifiable_rsd and not on_bound[n] for n in free}
    best_sim = {n: sim[n][0] for n in names}
    residuals = {}
    for n in names:
        e = best_sim[n] - trace.signals[n]
        residuals[n] = {"rms": float(np.sqrt(np.mean(e**2))), "max_abs": float(np.max(np.abs(e))),
                        "range": float(np.ptp(trace.signals[n])),
                        "nrmse": float(np.sqrt(np.mean(e**2)) / (np.ptp(trace.signals[n]) or 1.0))}
    return FitResult(
        free=free, start=start, fitted=fitted, rsd=rsd, identifiable=identifiable,
        cost_start=cost_start, cost=float(np.mean(r0**2)), evaluations=counts["evaluations"],
        env_steps=counts["evaluations"] * steps, params=with_values(base, fitted),
        residuals=residuals, simulated=best_sim,
    )


# -- output ----------------------------------------------------------------------------------


def _toml_value(v: Any) -> str:
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(float(v)) if isinstance(v, float) else json.dumps(v)


def fitted_toml(result: FitResult) -> str:
    """A partial parameter file holding the fitted values (loadable by every front), with a
    comment per value: start, fitted, relative uncertainty, identifiable."""
    sections: dict[str, list[str]] = {}
    for name in result.free:
        note = (f"# start {result.start[name]:.6g}, fitted {result.fitted[name]:.6g}, "
                f"± {result.rsd[name]:.2%}" + ("" if result.identifiable[name] else
                                               ", NOT identifiable from these data"))
        tables = TABLE_SCALES.get(name)
        if tables:
            for table in tables:
                section, key = table.rsplit(".", 1)
                t = _get(result.params, table)
                sections.setdefault(f"{section}.{key}", []).extend(
                    [f"{note} (scale of the table's y)", f"x = {_toml_value(t['x'])}",
                     f"y = {_toml_value(t['y'])}"])
        else:
            section, key = name.rsplit(".", 1)
            sections.setdefault(section, []).extend(
                [note, f"{key} = {_toml_value(_get(result.params, name))}"])
    lines = [f"# Fitted by `python -m clutch_env fit`: cost {result.cost_start:.4g} -> "
             f"{result.cost:.4g}, {result.evaluations} plant evaluations."]
    for section, body in sections.items():
        lines += ["", f"[{section}]", *body]
    return "\n".join(lines) + "\n"


def report_markdown(result: FitResult) -> str:
    """The residual statistics and the identifiability table."""
    lines = ["# Fit report", "",
             f"Objective (mean squared range-normalised error): {result.cost_start:.4g} at the start, "
             f"{result.cost:.4g} fitted; {result.evaluations} plant evaluations, "
             f"{result.env_steps} env-steps.", "",
             "| parameter | start | fitted | relative std | pinned down by the data |",
             "|---|---:|---:|---:|---|"]
    for n in result.free:
        lines.append(f"| `{n}` | {result.start[n]:.6g} | {result.fitted[n]:.6g} | "
                     f"{result.rsd[n]:.2%} | {'yes' if result.identifiable[n] else 'no'} |")
    lines += ["", "| signal | RMS error | max abs error | measured range | RMS / range |",
              "|---|---:|---:|---:|---:|"]
    for n, s in result.residuals.items():
        lines.append(f"| `{n}` | {s['rms']:.4g} | {s['max_abs']:.4g} | {s['range']:.4g} | {s['nrmse']:.2%} |")
    return "\n".join(lines) + "\n"


def plot(result: FitResult, trace: Trace, path: str) -> None:
    """Measured against fitted, one panel per signal (as the paper's Fig. 6)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(trace.signals)
    fig, axes = plt.subplots(len(names) + 1, 1, figsize=(8, 2.2 * (len(names) + 1)), sharex=True)
    axes[0].plot(trace.t, trace.i_c, color="k")
    axes[0].set_ylabel("i_c [A]")
    for ax, n in zip(axes[1:], names):
        ax.plot(trace.t, trace.signals[n], ".", ms=2, label="measured")
        ax.plot(trace.t, result.simulated[n], label="fitted")
        ax.set_ylabel(n)
    axes[1].legend(loc="best")
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


# -- command line ----------------------------------------------------------------------------


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", required=True, help="trace CSV: t,i_c and measured signals (SI units)")
    p.add_argument("--free", default=None, help="comma-separated parameters to fit (default: per signal)")
    p.add_argument("--params", default=None, help="start parameters (.toml/.json; default: the defaults)")
    p.add_argument("--out", required=True, help="fitted parameter file (.toml)")
    p.add_argument("--report", default=None, help="directory for report.md and fit.png")
    p.add_argument("--generations", type=int, default=200, help="CMA-ES generations at most (stops earlier when converged)")
    p.add_argument("--bound", type=float, default=2.0, help="search within [start/bound, start*bound]")
    p.add_argument("--initial", default="closed", help="actuator start: closed, open, kiss_point")
    p.add_argument("--period", type=float, default=1e-3, help="control period of the replay [s]")
    p.add_argument("--seed", type=int, default=0, help="CMA-ES seed")
    _progress.add_argument(p)


def main(args: argparse.Namespace) -> None:
    try:
        trace = read_trace(args.data)
        params = _options.params_file(args.params) if args.params else None
        free = [f.strip() for f in args.free.split(",") if f.strip()] if args.free else None
        result = fit(trace, params=params, free=free, generations=args.generations, bound=args.bound,
                     initial=args.initial, period=args.period, seed=args.seed, progress=args.progress_bar)
    except (ValueError, TypeError, OSError) as e:
        print(f"clutch_env fit: {e}", file=sys.stderr)
        raise SystemExit(2) from None
    with open(args.out, "w", encoding="utf-8") as f:
        f.write(fitted_toml(result))
    text = report_markdown(result)
    if args.report:
        os.makedirs(args.report, exist_ok=True)
        with open(os.path.join(args.report, "report.md"), "w", encoding="utf-8") as f:
            f.write(text)
        plot(result, trace, os.path.join(args.report, "fit.png"))
    print(text)
