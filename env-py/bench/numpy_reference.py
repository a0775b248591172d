"""A NumPy reference of the plant: what an RL practitioner writes first (issue 15).

The plant of docs/MODEL.md (solenoid, spool valve with dead zone and flow forces, orifices,
6-mode fluid line, chamber, release bearing with the Belleville hysteresis, pressure plate
with cushion and lining contact, friction with the stick band, driveline and vehicle, the
lining's two-node heat model with its fade) written as one ODE ``dy/dt = f(y, i_c)`` over
arrays of N envs and integrated by the classic 4-stage Runge-Kutta method at a fixed 20 µs
step (50 steps per 1 ms control period), the coil current held over each period. Restricted
to the default ``engagement`` task: the held engine torque (``scenario.engine_torque``), one
parameter set for all envs (``Params::default()``, read from the package), no map engine.

What is *not* the ODE that the project integrates, and how it is treated here:

- the orifice flow ``q_1`` is algebraic: solved in closed form against the line's static
  feedthrough ``p_1 = Σp_i + D_11·q_1 + D_12·p_2`` at every stage (``valve::solve_orifice``);
- the inelastic stops (spool ±stroke, bearing 0 and full travel, plate lift stop): against
  a stop, moving or pushed into it, the right-hand side holds position and velocity (so the
  piston sweeps no chamber volume there), and after each RK4 step the position is clipped
  and the velocity into the stop zeroed; the chamber's clamp at tank pressure likewise;
- the Belleville hysteresis band (set-valued dry friction) is a *switching* (Karnopp-type)
  law: a moving bearing feels the band edge against its velocity; a bearing at rest
  (``v_c1 == 0``) feels whatever force inside the band holds it (so it stays at rest), and a
  bearing whose velocity changes sign within a step is stopped there (``v_c1 = 0``) and
  restarts in the next step only if the force leaves the band;
- the clutch's stick band is the model's own continuous law (``T_c = s_c·ω_rel`` inside
  ``|ω_rel| < ω_0``), integrated explicitly (a *smooth* stick-slip law: no switching; its
  stiffness ``s_c/J`` ≈ 3·10⁴ 1/s is inside RK4's stability region at 20 µs).

Known limitation of the method (not hidden by the check): with the fill or dump port open
and a pressure drop inside the orifice's laminar band (the chamber at supply pressure), the
orifice-line loop has a time constant of ≈ 3 µs, outside RK4's stability region at 20 µs;
the inlet pressure ``p_1`` then chatters in a bounded limit cycle (the turbulent branch's
falling conductance bounds it). The project steps that loop implicitly.

Commands (after ``pip install ./env-py``):

    python env-py/bench/numpy_reference.py --check   # accuracy against the native Fig. 6 run
    python env-py/bench/numpy_reference.py --bench   # env-steps/s, NumPy vs ClutchVectorEnv

Parameters come from ``clutch_env.default_options()["params"]`` and the initial state from
``clutch_env.simulate(..., duration=0)`` (the package's own initial state), so no parameter
value is copied here (only constants of the code that are not parameters: g, the contact
damping's ramp, the faded μ's floor, the Walther law's reference temperatures).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import time
from typing import Any

import numpy as np

import clutch_env

#: Integration step of the reference [s] (issue 15: "RK4 at 20 µs").
STEP = 20e-6
#: Control period [s], the default of the environment.
PERIOD = 1e-3
#: g [m/s²], as `env_core::params::GRAVITY` (a constant of nature, not a parameter).
GRAVITY = 9.80665
#: Contact-damping ramp [m], `env_core::plate::CONTACT_DAMPING_RAMP` (a constant of the code).
CONTACT_DAMPING_RAMP = 20e-6
#: Floor of the faded μ [-], `env_core::params::MIN_FADED_MU`.
MIN_FADED_MU = 0.05
#: The oil's reference temperatures [°C] of the Walther law (`params::REFERENCE_TEMPERATURE`,
#: `HOT_REFERENCE_TEMPERATURE`).
T_REF, T_HOT = 40.0, 100.0


def walther(t1: float, nu1: float, t2: float, nu2: float, temperature: float) -> float:
    """ASTM D341 viscosity [m²/s] through two points, as `params::walther`."""
    w = lambda nu: math.log10(math.log10(nu * 1e6 + 0.7))  # noqa: E731
    x = lambda c: math.log10(c + 273.15)  # noqa: E731
    v = w(nu1) + (w(nu2) - w(nu1)) * (x(temperature) - x(t1)) / (x(t2) - x(t1))
    return (10.0 ** (10.0 ** v) - 0.7) * 1e-6


def stops(x, v, a, lo, hi):
    """`(dx/dt, dv/dt)` of a mass between inelastic stops at `lo` and `hi`: against a stop,
    moving or pushed into it, neither position nor velocity changes (the contact force
    cancels the others; the velocity into the stop is zeroed after the step)."""
    blocked = ((x >= hi) & ((v > 0.0) | ((v == 0.0) & (a > 0.0)))) | (
        (x <= lo) & ((v < 0.0) | ((v == 0.0) & (a < 0.0))))
    return np.where(blocked, 0.0, v), np.where(blocked, 0.0, a)


class Plant:
    """The constants of the plant, derived from a parameter dict (the JSON of `Params`)."""

    def __init__(self, p: dict[str, Any]):
        if p["engine"]["model"] != "held" or p["scenario"]["task"] != "engagement":
            raise ValueError("the reference covers the engagement task with the held engine only")
        if p["friction"]["paper_torque_cap"]:
            raise ValueError("friction.paper_torque_cap = true is not covered by the reference")
        self.p = p
        so, va, fl, li = p["solenoid"], p["valve"], p["fluid"], p["line"]
        ac, pl, fr, dl = p["actuator"], p["plate"], p["friction"], p["driveline"]
        # Solenoid.
        self.k_fc, self.tau_c = so["force_constant"], so["time_constant"]
        self.i_min, self.i_max = so["current_min"], so["current_max"]
        # Valve.
        self.va = va
        self.flow_gain = va["discharge_coefficient"] * math.sqrt(2.0 / fl["density"])
        self.sqrt_tr = math.sqrt(va["laminar_pressure"])
        # Fluid at its temperature.
        temp = fl["temperature"]
        nu = fl["kinematic_viscosity"] if temp == T_REF else walther(
            T_REF, fl["kinematic_viscosity"], T_HOT, fl["kinematic_viscosity_100"], temp)
        beta_factor = math.exp(-fl["bulk_modulus_temperature_coefficient"] * (temp - T_REF))
        beta_line = fl["line_bulk_modulus"] * beta_factor
        self.beta = fl["chamber_bulk_modulus"] * beta_factor
        # Line (docs/MODEL.md §2.4), with the static feedthrough of the truncated tail.
        rho, l, r0, j = fl["density"], li["length"], li["inner_radius"], li["modes"]
        area = math.pi * r0 * r0
        c = math.sqrt(beta_line / rho)
        self.sigma = 8.0 * nu / (r0 * r0)
        self.a = 2.0 * beta_line / (area * l)
        self.d = 2.0 * area / (rho * l)
        k = 2.0 * np.arange(j) + 1.0
        sign = np.where(np.arange(j) % 2 == 0, 1.0, -1.0)
        b = sign * k * math.pi * c * c / (l * l)
        omega = k * math.pi * c / (2.0 * l)
        resistance = 8.0 * rho * nu * l / (math.pi * r0 ** 4)
        r_modal = float(np.sum(self.a * self.sigma / omega ** 2))
        t_modal = float(np.sum(b / omega ** 2))
        self.d11, self.d12, self.d21 = resistance - r_modal, 1.0 - t_modal, 1.0 - t_modal
        self.modes = j
        self.b_over_d = (b / self.d)[:, None]
        self.b_over_a = (b / self.a)[:, None]
        # Actuator.
        self.ac = ac
        self.be_x = np.asarray(ac["belleville_engage"]["x"], float)
        self.be_y = np.asarray(ac["belleville_engage"]["y"], float)
        self.bc_x = np.asarray(ac["belleville_disengage"]["x"], float)
        self.bc_y = np.asarray(ac["belleville_disengage"]["y"], float)
        # Plate.
        self.pl = pl
        self.kiss = pl["kiss_travel"] + pl["kiss_point_offset"]
        self.cu_x = np.asarray(pl["cushion"]["x"], float)
        self.cu_y = np.asarray(pl["cushion"]["y"], float)
        self.contact_slope = pl["contact_damping"] / CONTACT_DAMPING_RAMP
        # Friction.
        self.fr = fr
        # Driveline and road load.
        self.dl = dl
        self.r_g = dl["gear_ratios"][p["scenario"]["gear"] - 1] * dl["final_drive"]
        self.j_w = dl["vehicle_mass"] * dl["tyre_radius"] ** 2 + dl["wheel_inertia"]
        weight = dl["vehicle_mass"] * GRAVITY
        self.rolling = weight * dl["rolling_coefficient"] * math.cos(dl["grade"])
        self.grade_force = weight * math.sin(dl["grade"])
        self.drag = 0.5 * dl["air_density"] * dl["drag_area"]
        self.t_e = p["scenario"]["engine_torque"]
        self.th = p["thermal"]
        # State layout: rows of the (S, N) state array.
        names = ["f_m", "x_v", "v_v"] + [f"line_p{i + 1}" for i in range(j)] + [
            f"line_q{i + 1}" for i in range(j)] + [
            "p_2", "x_c1", "v_c1", "x_c2", "v_c2",
            "omega_e", "omega_c2", "omega_g", "omega_w", "theta_cg", "theta_gw", "friction_loss"]
        self.index = {n: k for k, n in enumerate(names)}
        self.size = len(names)
        self.lp = slice(3, 3 + j)
        self.lq = slice(3 + j, 3 + 2 * j)

    # The laws of the parts, vectorised over envs.

    def mu(self, omega_rel: np.ndarray, offset: np.ndarray) -> np.ndarray:
        """μ(ω_rel) with the fade `offset` (≤ 0) and its floor, as `Friction::mu`."""
        fr = self.fr
        v = np.minimum(fr["radius"] * np.abs(omega_rel), fr["max_sliding_speed"])
        c1, c2, c3, c4 = fr["coefficients"]
        mu = fr["scale"] * ((((c4 * v + c3) * v + c2 + fr["slope"]) * v) + c1)
        return np.maximum(mu + offset, np.where(offset < 0.0, MIN_FADED_MU, 0.0))

    def orifice(self, x_v: np.ndarray, p_free: np.ndarray):
        """`(q_1, fill, dump)`: the orifice flow solved against `p_1 = p_free + D_11·q_1`."""
        va = self.va
        g, cap = va["area_gradient"], va["port_area_max"]
        # np.minimum/np.maximum: np.clip costs ≈ 5× more per call on small arrays.
        fill = np.minimum(np.maximum(g * (x_v - va["fill_overlap"]), 0.0), cap)
        dump = np.minimum(np.maximum(g * (va["dump_overlap"] - x_v), 0.0), cap)
        k = self.flow_gain * np.where(fill > 0.0, fill, dump)
        d = np.where(fill > 0.0, va["supply_pressure"], va["tank_pressure"]) - p_free
        z, tr = self.d11, va["laminar_pressure"]
        q_lam = k * d / (self.sqrt_tr + k * z)
        k2 = k * k
        ad = np.abs(d)
        den = k2 * z + np.sqrt(k2 * k2 * z * z + 4.0 * k2 * ad)
        q_turb = np.sign(d) * 2.0 * k2 * ad / np.where(den > 0.0, den, 1.0)
        q = np.where(np.abs(d - z * q_lam) <= tr, q_lam, q_turb)
        return q, fill, dump

    def hysteresis(self, y: np.ndarray):
        """`(f_b, F)`: the Belleville force on the bearing and the other forces on it."""
        x, v = y[self.index["x_c1"]], y[self.index["v_c1"]]
        fe = np.interp(x, self.be_x, self.be_y)
        fc = np.interp(x, self.bc_x, self.bc_y)
        mean, half = 0.5 * (fe + fc), 0.5 * (fe - fc)
        ac = self.ac
        force = ac["piston_area"] * y[self.index["p_2"]] - ac["bearing_damping"] * v - mean
        # Switching law: the band edge against the motion; at rest, the holding force.
        f_h = np.where(v != 0.0, np.sign(v) * half, np.minimum(np.maximum(force, -half), half))
        return mean + f_h, force - f_h

    def clamp_load(self, x_c2: np.ndarray) -> np.ndarray:
        return self.pl["lining_stiffness"] * np.maximum(self.kiss - x_c2, 0.0)

    def band_slope(self, offset: np.ndarray) -> np.ndarray:
        """`R·μ(ω_0)/ω_0` [m s] of the stick band per newton of clamp load (fade `offset`)."""
        w0 = self.fr["stick_speed"]
        return self.fr["radius"] * self.mu(np.full_like(offset, w0), offset) / w0

    def clutch_torque(self, omega_rel, n_c, offset, band_slope):
        """`T_c` [N m]: Coulomb outside the stick band, `s_c·ω_rel` inside (continuous)."""
        slip = np.sign(omega_rel) * self.fr["radius"] * self.mu(omega_rel, offset) * n_c
        inside = np.abs(omega_rel) < self.fr["stick_speed"]
        return np.where(inside, band_slope * n_c * omega_rel, slip)

    def rhs(self, y: np.ndarray, i_c: np.ndarray, fade: np.ndarray,
            band_slope: np.ndarray) -> np.ndarray:
        """`dy/dt` of the (S, N) state `y` under coil currents `i_c`, μ offsets `fade` and
        stick-band slopes `band_slope` (the last two held over the period)."""
        ix, va, ac, pl, dl = self.index, self.va, self.ac, self.pl, self.dl
        dy = np.empty_like(y)
        f_m, x_v, v_v = y[0], y[1], y[2]
        lp, lq = y[self.lp], y[self.lq]
        p_2 = y[ix["p_2"]]
        x_c1, v_c1 = y[ix["x_c1"]], y[ix["v_c1"]]
        x_c2, v_c2 = y[ix["x_c2"]], y[ix["v_c2"]]
        w_e, w_c2 = y[ix["omega_e"]], y[ix["omega_c2"]]
        w_g, w_w = y[ix["omega_g"]], y[ix["omega_w"]]
        th_cg, th_gw = y[ix["theta_cg"]], y[ix["theta_gw"]]
        # Solenoid, spool, orifice, line.
        dy[0] = (self.k_fc * i_c - f_m) / self.tau_c
        p_free = lp.sum(axis=0) + self.d12 * p_2
        q_1, fill, dump = self.orifice(x_v, p_free)
        p_1 = p_free + self.d11 * q_1
        q_2 = lq.sum(axis=0) + self.d21 * q_1
        cf = va["flow_force_coefficient"]
        f_flow = cf * fill * (va["supply_pressure"] - p_1) - cf * dump * (p_1 - va["tank_pressure"])
        a_v = (f_m - va["spring_rate"] * x_v - va["preload"] - f_flow
               - va["damping"] * v_v) / va["spool_mass"]
        dy[1], dy[2] = stops(x_v, v_v, a_v, -va["stroke"], va["stroke"])
        dy[self.lp] = -self.b_over_d * lq + self.a * q_1
        dy[self.lq] = self.b_over_a * lp - self.sigma * lq - self.d * p_2
        # Chamber, bearing.
        f_b, net = self.hysteresis(y)
        dx_c1, dy[ix["v_c1"]] = stops(x_c1, v_c1, net / ac["bearing_mass"], 0.0,
                                      ac["bearing_travel"])
        dy[ix["x_c1"]] = dx_c1
        # The piston sweeps volume at the rate its position changes (0 against a stop).
        volume = ac["dead_volume"] + ac["piston_area"] * x_c1
        dp_2 = self.beta / volume * (q_2 - ac["piston_area"] * dx_c1)
        dy[ix["p_2"]] = np.where((p_2 <= va["tank_pressure"]) & (dp_2 < 0.0), 0.0, dp_2)
        # Plate.
        n_c = self.clamp_load(x_c2)
        cushion = np.interp(x_c2, self.cu_x, self.cu_y)
        depth = np.minimum(np.maximum(self.kiss - x_c2, 0.0), CONTACT_DAMPING_RAMP)
        damping = pl["damping"] + self.contact_slope * depth
        a_c2 = (ac["lever_ratio"] * f_b - cushion + n_c - damping * v_c2) / pl["mass"]
        dy[ix["x_c2"]], dy[ix["v_c2"]] = stops(x_c2, v_c2, a_c2, -np.inf, pl["lift_stop"])
        # Friction, driveline, road load.
        omega_rel = w_e - w_c2
        t_c = self.clutch_torque(omega_rel, n_c, fade, band_slope)
        t_cg = dl["main_shaft_stiffness"] * th_cg + dl["main_shaft_damping"] * (w_c2 - w_g)
        t_gw = (dl["drive_shaft_stiffness"] * th_gw
                + dl["drive_shaft_damping"] * (w_g / self.r_g - w_w))
        v = dl["tyre_radius"] * w_w
        rolling = self.rolling * np.minimum(np.maximum(v / 0.1, -1.0), 1.0)
        t_r = dl["tyre_radius"] * (rolling + self.grade_force
                                   + self.drag * v * np.abs(v))
        dy[ix["omega_e"]] = (self.t_e - t_c) / dl["engine_inertia"]
        dy[ix["omega_c2"]] = (t_c - t_cg) / dl["disc_inertia"]
        dy[ix["omega_g"]] = ((t_cg - dl["gearbox_damping"] * w_g - t_gw / self.r_g)
                             / dl["gearbox_inertia"])
        dy[ix["omega_w"]] = (t_gw - t_r) / self.j_w
        dy[ix["theta_cg"]] = w_c2 - w_g
        dy[ix["theta_gw"]] = w_g / self.r_g - w_w
        dy[ix["friction_loss"]] = t_c * omega_rel
        return dy

    def project(self, y: np.ndarray, v_c1_before: np.ndarray) -> None:
        """Stops, cavitation clamp and the hysteresis band's stop, after each RK4 step."""
        ix = self.index
        stroke = self.va["stroke"]
        for k_x, k_v, lo, hi in ((1, 2, -stroke, stroke),
                                 (ix["x_c1"], ix["v_c1"], 0.0, self.ac["bearing_travel"]),
                                 (ix["x_c2"], ix["v_c2"], -np.inf, self.pl["lift_stop"])):
            x, v = y[k_x], y[k_v]
            np.clip(x, lo, hi, out=x)
            v[(x <= lo) & (v < 0.0)] = 0.0
            v[(x >= hi) & (v > 0.0)] = 0.0
        v = y[ix["v_c1"]]
        v[v * v_c1_before < 0.0] = 0.0
        np.maximum(y[ix["p_2"]], self.va["tank_pressure"], out=y[ix["p_2"]])


class Reference:
    """N plants of one parameter set stepped one control period at a time."""

    def __init__(self, params: dict[str, Any], state0: dict[str, float], n: int):
        self.plant = Plant(params)
        self.n = n
        self.y = np.empty((self.plant.size, n))
        for name, k in self.plant.index.items():
            self.y[k] = state0[name]
        self.temp_surface = np.full(n, state0["temp_surface"])
        self.temp_body = np.full(n, state0["temp_body"])
        th = params["thermal"]
        g, h, half = th["conductance"], th["convection"], 0.5 * PERIOD
        self.thermal = np.linalg.inv(np.array([
            [th["surface_capacity"] + half * g, -half * g],
            [-half * g, th["body_capacity"] + half * (g + h)]]))
        self.steps = round(PERIOD / STEP)

    def step(self, i_c: np.ndarray) -> None:
        """One control period under the coil currents `i_c` [A] (held, clipped)."""
        pl = self.plant
        i_c = np.clip(np.broadcast_to(np.asarray(i_c, float), (self.n,)), pl.i_min, pl.i_max)
        fr = pl.fr
        over = np.maximum(self.temp_surface - fr["fade_temperature"], 0.0)
        fade = -fr["scale"] * fr["fade_rate"] * over
        slope = pl.band_slope(fade)
        e_start = self.y[pl.index["friction_loss"]].copy()
        h = STEP
        kv = pl.index["v_c1"]
        for _ in range(self.steps):
            y = self.y
            k1 = pl.rhs(y, i_c, fade, slope)
            k2 = pl.rhs(y + 0.5 * h * k1, i_c, fade, slope)
            k3 = pl.rhs(y + 0.5 * h * k2, i_c, fade, slope)
            k4 = pl.rhs(y + h * k3, i_c, fade, slope)
            v_before = y[kv].copy()
            self.y = y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            pl.project(self.y, v_before)
        # The lining heat once per period (as `thermal.rs`: trapezoidal, implicit).
        th = self.plant.th
        heat = self.y[pl.index["friction_loss"]] - e_start
        flow = th["conductance"] * (self.temp_surface - self.temp_body)
        loss = th["convection"] * (self.temp_body - th["housing_temperature"])
        r0, r1 = heat - PERIOD * flow, PERIOD * (flow - loss)
        m = self.thermal
        self.temp_surface = self.temp_surface + m[0, 0] * r0 + m[0, 1] * r1
        self.temp_body = self.temp_body + m[1, 0] * r0 + m[1, 1] * r1

    def signals(self) -> dict[str, np.ndarray]:
        """The compared outputs of the current state."""
        pl, y, ix = self.plant, self.y, self.plant.index
        f_b, _ = pl.hysteresis(y)
        p_free = y[pl.lp].sum(axis=0) + pl.d12 * y[ix["p_2"]]
        q_1, _, _ = pl.orifice(y[1], p_free)
        return {
            "x_v": y[1].copy(), "p_1": p_free + pl.d11 * q_1, "p_2": y[ix["p_2"]].copy(),
            "x_c1": y[ix["x_c1"]].copy(),
            "f_b": f_b, "x_c2": y[ix["x_c2"]].copy(), "n_c": pl.clamp_load(y[ix["x_c2"]]),
            "slip": y[ix["omega_e"]] - y[ix["omega_c2"]], "omega_w": y[ix["omega_w"]].copy(),
            "temp_surface": self.temp_surface.copy(),
        }


def initial_state(params: dict[str, Any], initial: str) -> dict[str, float]:
    """The package's initial state (row 0 of an open-loop run of zero duration)."""
    run = clutch_env.simulate([(0.0, 0.0)], params=params, initial=initial, duration=0.0)
    return {k: float(v[0]) for k, v in run.items()}


def default_params() -> dict[str, Any]:
    return clutch_env.default_options()["params"]


#: Signals of the accuracy check: (name in the reference and the native run, label).
CHECKED = [
    ("x_v", "spool position x_v"),
    ("p_1", "valve-side line pressure p_1"),
    ("p_2", "chamber pressure p_2"),
    ("x_c1", "bearing position x_c1"),
    ("f_b", "Belleville force f_b"),
    ("n_c", "clamp load n_c"),
    ("slip", "slip speed ω_e − ω_c2"),
    ("omega_w", "wheel speed ω_w"),
    ("temp_surface", "surface temperature T_s"),
]


def check() -> dict[str, float]:
    """Runs the Fig. 6 open-loop profile (from closed) natively and in the reference with the
    same per-period currents; prints and returns max |Δ| per signal in % of the native range."""
    params = default_params()
    native = clutch_env.simulate("fig6", params=params, initial="closed")
    native["slip"] = native["omega_e"] - native["omega_c2"]
    ref = Reference(params, {k: float(v[0]) for k, v in native.items()}, 1)
    currents = native["i_c"][1:]
    out = {name: [ref.signals()[name][0]] for name, _ in CHECKED}
    start = time.perf_counter()
    for i_c in currents:
        ref.step(np.array([i_c]))
        s = ref.signals()
        for name, _ in CHECKED:
            out[name].append(s[name][0])
    elapsed = time.perf_counter() - start
    t = native["t"]
    print(f"Fig. 6 profile from closed, {len(currents)} periods of {PERIOD * 1e3:g} ms: NumPy RK4 "
          f"at {STEP * 1e6:g} µs against the native plant ({elapsed:.1f} s)\n")
    print("| signal | native range | max deviation [% of range] | at t [s] |")
    print("|---|---:|---:|---:|")
    result = {}
    for name, label in CHECKED:
        a, b = np.asarray(out[name]), native[name]
        span = float(b.max() - b.min())
        dev = np.abs(a - b)
        k = int(np.argmax(dev))
        pct = 100.0 * dev[k] / span if span > 0 else float("nan")
        result[name] = pct
        print(f"| {label} | {b.min():.4g} … {b.max():.4g} | {pct:.3f} | {t[k]:.3f} |")
    return result


def time_reference(n: int, periods: int, i_c: float, params, state0) -> float:
    ref = Reference(params, state0, n)
    currents = np.full(n, i_c)
    ref.step(currents)  # warm-up
    start = time.perf_counter()
    for _ in range(periods):
        ref.step(currents)
    return n * periods / (time.perf_counter() - start)


def time_project(n: int, steps: int, action: float) -> float:
    env = clutch_env.ClutchVectorEnv(num_envs=n)
    env.reset(seed=0)
    actions = np.full((n, 1), action, dtype=np.float32)
    env.step(actions)  # warm-up
    start = time.perf_counter()
    for _ in range(steps):
        env.step(actions)
    rate = n * steps / (time.perf_counter() - start)
    env.close()
    return rate


#: Per N: (NumPy periods, project steps) per timed run (each ≈ 0.2-2 s on 2 loaded cores).
HORIZONS = {1: (8, 5000), 64: (8, 1000), 1024: (3, 100), 4096: (2, 30)}


def bench(repeats: int, action: float) -> None:
    params = default_params()
    state0 = initial_state(params, params["scenario"]["initial_actuator"])
    so = params["solenoid"]
    i_c = so["current_min"] + 0.5 * (action + 1.0) * (so["current_max"] - so["current_min"])
    print(f"env-steps/s (one env-step = one {PERIOD * 1e3:g} ms control period), medians of "
          f"{repeats} runs, constant action {action:.4g} (i_c = {i_c:.4g} A), default options, "
          f"from the default initial state ({params['scenario']['initial_actuator']})")
    print(f"machine: {platform.machine()}, {os.cpu_count()} CPUs, load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}, Python {platform.python_version()}, "
          f"NumPy {np.__version__}\n")
    rows = []
    for n, (periods, steps) in HORIZONS.items():
        ours, theirs = [], []
        for _ in range(repeats):  # interleaved, so that load hits both alike
            theirs.append(time_reference(n, periods, i_c, params, state0))
            ours.append(time_project(n, steps, action))
        rows.append((n, periods, steps, statistics.median(theirs), statistics.median(ours)))
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}\n")
    print("| N | NumPy periods / run | project steps / run | NumPy RK4 20 µs "
          "| ClutchVectorEnv | ratio |")
    print("|---:|---:|---:|---:|---:|---:|")
    for n, periods, steps, a, b in rows:
        print(f"| {n} | {periods} | {steps} | {a:,.0f} | {b:,.0f} | {b / a:,.0f}× |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="accuracy against the native Fig. 6 run")
    ap.add_argument("--bench", action="store_true", help="env-steps/s against ClutchVectorEnv")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs per N and side (median)")
    ap.add_argument("--action", type=float, default=-1.0 / 3.0,
                    help="constant direct action in [-1, 1] (default -1/3 ≈ 0.5 A)")
    args = ap.parse_args()
    if not (args.check or args.bench):
        ap.error("give --check and/or --bench")
    if args.check:
        check()
        print()
    if args.bench:
        bench(args.repeats, args.action)


if __name__ == "__main__":
    main()
