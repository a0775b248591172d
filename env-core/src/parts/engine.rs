//! The engine (docs/MODEL.md §6): `J_e·ω̇_e = T_e − T_c` with `T_e` the delivered (net) torque.
//!
//! - full-load curve `T_max(ω_e)` (table) and motoring drag `T_f = a + b·ω_e`;
//! - the engine control unit, run once per control period ([`Engine::control`]): the command
//!   `T_cmd = clamp(T_req + T_gov, −T_f, T_max)` from the torque request `T_req` (the TCU's,
//!   [`super::tcu`], or the agent's) and the idle governor `T_gov`, a PI loop on
//!   `ω_idle − ω_e` with output and integral limited to `[0, T_gov,max]` (anti-windup); the rev
//!   limiter cuts the fuel above `ω_cut` and restores it below `ω_restore` (hysteresis);
//! - the torque response ([`TorqueLag::step`], every half driveline sub-step `H/2`): the
//!   air-path torque `T_air` follows `T_cmd` as a first-order lag, exact for the held command,
//!   with time constant `τ_up` when the command is above it and `τ_down` when below; the
//!   delivered torque is `T_air`, or `−T_f` while the fuel is cut (a fuel cut acts within one
//!   combustion).
//!
//! With [`EngineModel::Held`] the delivered torque is `scenario.engine_torque` throughout.

use crate::declare::{parameters, range, table, within, ANY};
use crate::numeric::{gather_fields, Real, Table};
use serde::{Deserialize, Serialize};

/// Which engine model drives the flywheel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum EngineModel {
    /// `T_e = scenario.engine_torque`, held during the whole episode (the paper's bench; the
    /// default). The other engine parameters are not used.
    #[default]
    Held,
    /// The engine of docs/MODEL.md §6 (this module): full-load curve, motoring drag, first-order
    /// torque response, rev limiter with fuel cut and idle governor, driven by the torque
    /// request of the TCU ([`TorqueManagementParams`](super::tcu::TorqueManagementParams)) or of the agent (`coordinated` action).
    Map,
}
crate::declare::any_value!(EngineModel);

parameters! {
    /// The engine (docs/MODEL.md §6; all values R for a 1.6 l petrol engine unless marked L).
    pub struct EngineParams {
        /// Engine model. Default `held` (today's scenario, bit for bit).
        model: EngineModel = EngineModel::Held, "–",
            ANY;
        /// `T_max(ω_e)` \[N m over rad/s\], full-load (net) torque curve, linear between points and
        /// constant beyond them. Default 120 N m at 85 rad/s, 180 N m over 250-450 rad/s,
        /// 140 N m at 650 rad/s (R).
        full_load: Table = Table::new(vec![85.0, 250.0, 450.0, 650.0], vec![120.0, 180.0, 180.0, 140.0]), "R",
            table(
                within(0.0, 2000.0, "rad/s", "engine speeds: at most 19 000 rpm"),
                within(0.0, 5000.0, "N m", "torques must be ≥ 0; default peak 180, trucks ≤ 3500"),
            );
        /// `T_f = a + b·ω_e` motoring drag: `a` \[N m\]. Default 10 (R).
        drag_constant: f64 = 10.0, "R",
            range(0.0, 200.0, "N m", "default 10");
        /// `T_f = a + b·ω_e` motoring drag: `b` \[N m s/rad\]. Default 0.02 (R).
        drag_slope: f64 = 0.02, "R",
            range(0.0, 1.0, "N m s/rad", "default 0.02");
        /// Time constant of the torque response when the command rises \[s\] (manifold filling).
        /// Default 0.15 (L).
        rise_time_constant: f64 = 0.15, "L",
            range(1e-3, 2.0, "s", "default 0.15 (manifold filling)");
        /// Time constant of the torque response when the command falls \[s\] (spark retard).
        /// Default 0.02 (L).
        fall_time_constant: f64 = 0.02, "L",
            range(1e-3, 1.0, "s", "default 0.02 (spark retard)");
        /// Rev limiter: fuel cut above this speed \[rad/s\]. Default 680 (L: 6500 rpm). Also the
        /// threshold of the `time_above_limiter` metric, for every engine model.
        limiter_cut_speed: f64 = 680.0, "L",
            range(50.0, 2000.0, "rad/s", "default 680 (6500 rpm)");
        /// Rev limiter: fuel restored below this speed \[rad/s\]. Default 660 (L).
        limiter_restore_speed: f64 = 660.0, "L",
            range(50.0, 2000.0, "rad/s", "default 660");
        /// Idle governor set-point \[rad/s\]. Default 84 (L: 800 rpm).
        idle_speed: f64 = 84.0, "L",
            range(20.0, 300.0, "rad/s", "default 84 (800 rpm)");
        /// Idle governor proportional gain \[N m s/rad\]. Default 1.2 (R: with the integral gain,
        /// ≈ 4 rad/s closed-loop bandwidth on `J_e` = 0.2 kg m² through the 0.15 s torque lag).
        idle_gain: f64 = 1.2, "R",
            range(0.0, 50.0, "N m s/rad", "default 1.2");
        /// Idle governor integral gain \[N m/rad\]. Default 4 (R).
        idle_integral_gain: f64 = 4.0, "R",
            range(0.0, 200.0, "N m/rad", "default 4");
        /// Largest torque the idle governor adds \[N m\]. Default 60 (L).
        idle_torque_max: f64 = 60.0, "L",
            range(0.0, 1000.0, "N m", "default 60");
        /// Speed below which the engine stalls \[rad/s\]; the tasks with the map engine use it as
        /// the stall failure limit. Default 50 (L).
        stall_speed: f64 = 50.0, "L",
            range(0.0, 300.0, "rad/s", "default 50");
    }
    relations(s, v) {
        if s.limiter_cut_speed <= s.limiter_restore_speed {
            v.broken(
                "limiter_cut_speed",
                s.limiter_cut_speed,
                "must exceed limiter_restore_speed (hysteresis)",
            );
        }
        if s.stall_speed >= s.idle_speed {
            v.broken("stall_speed", s.stall_speed, "must be below idle_speed");
        }
    }
}

/// The engine's evolving values (stored in the plant state).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EngineState<T: Real = f64> {
    /// `T_e` \[N m\], delivered torque.
    pub delivered: T,
    /// `T_air` \[N m\], air-path torque (the lagged command).
    pub air: T,
    /// `T_cmd` \[N m\], the command of the present period.
    pub command: T,
    /// Fuel cut by the rev limiter.
    pub fuel_cut: T::Mask,
    /// Integral part of the idle governor \[N m\].
    pub governor: T,
    /// `T_f` \[N m\], the drag of the present period.
    pub drag: T,
}
gather_fields!(EngineState {
    delivered,
    air,
    command,
    fuel_cut,
    governor,
    drag
});

/// The engine with its derived constants.
#[derive(Debug, Clone, PartialEq)]
pub struct Engine {
    model: EngineModel,
    held_torque: f64,
    full_load: Table,
    drag_constant: f64,
    drag_slope: f64,
    /// The torque response.
    lag: TorqueLag,
    cut_speed: f64,
    restore_speed: f64,
    idle_speed: f64,
    idle_gain: f64,
    idle_integral_gain: f64,
    idle_torque_max: f64,
}

impl Engine {
    /// The engine of `e` (holding `held_torque` \[N m\], `scenario.engine_torque`, if it is
    /// the held one), stepped every half driveline sub-step `h2 = H/2` \[s\].
    pub fn new(e: &EngineParams, held_torque: f64, h2: f64) -> Self {
        Self {
            model: e.model,
            held_torque,
            full_load: e.full_load.clone(),
            drag_constant: e.drag_constant,
            drag_slope: e.drag_slope,
            lag: TorqueLag {
                alpha_up: -(-h2 / e.rise_time_constant).exp_m1(),
                alpha_down: -(-h2 / e.fall_time_constant).exp_m1(),
            },
            cut_speed: e.limiter_cut_speed,
            restore_speed: e.limiter_restore_speed,
            idle_speed: e.idle_speed,
            idle_gain: e.idle_gain,
            idle_integral_gain: e.idle_integral_gain,
            idle_torque_max: e.idle_torque_max,
        }
    }

    /// Whether the engine is the map model (otherwise the torque is held).
    #[inline]
    pub fn is_map(&self) -> bool {
        self.model == EngineModel::Map
    }

    /// The held torque \[N m\] (`scenario.engine_torque`).
    #[inline]
    pub fn held_torque(&self) -> f64 {
        self.held_torque
    }

    /// `T_max(ω_e)` \[N m\].
    #[inline]
    pub fn max_torque(&self, omega_e: f64) -> f64 {
        self.full_load.eval(omega_e)
    }

    /// `T_f(ω_e)` \[N m\], motoring drag (≥ 0).
    #[inline]
    pub fn drag(&self, omega_e: f64) -> f64 {
        (self.drag_constant + self.drag_slope * omega_e.abs()).max(0.0)
    }

    /// The driver's demand torque \[N m\] at pedal position `d` in \[0, 1\]:
    /// `d·T_max − (1 − d)·T_f`.
    #[inline]
    pub fn demand_torque(&self, d: f64, omega_e: f64) -> f64 {
        d * self.max_torque(omega_e) - (1.0 - d) * self.drag(omega_e)
    }

    /// The engine control unit over one control period of `dt` \[s\]: idle governor, rev
    /// limiter and the command for torque request `request` \[N m\] at engine speed `ω_e`.
    pub fn control(&self, s: &mut EngineState, request: f64, omega_e: f64, dt: f64) {
        let e = self.idle_speed - omega_e;
        s.governor =
            (s.governor + self.idle_integral_gain * e * dt).clamp(0.0, self.idle_torque_max);
        let gov = (self.idle_gain * e + s.governor).clamp(0.0, self.idle_torque_max);
        if omega_e > self.cut_speed {
            s.fuel_cut = true;
        } else if omega_e < self.restore_speed {
            s.fuel_cut = false;
        }
        s.drag = self.drag(omega_e);
        s.command = (request + gov).clamp(-s.drag, self.max_torque(omega_e).max(-s.drag));
    }

    /// The torque response (the plant steps a copy of it in every half driveline sub-step).
    pub fn lag(&self) -> &TorqueLag {
        &self.lag
    }
}

/// The torque response of the air path: a first-order lag, exact for the held command, with
/// its own rate for rising and falling commands (one env, `T = f64`, or a lane group).
#[derive(Debug, Clone, PartialEq)]
pub struct TorqueLag<T = f64> {
    /// `1 − exp(−(h/2)/τ_up)` for a rising command.
    alpha_up: T,
    /// `1 − exp(−(h/2)/τ_down)` for a falling command.
    alpha_down: T,
}
gather_fields!(TorqueLag {
    alpha_up,
    alpha_down
});

impl<T: Real> TorqueLag<T> {
    /// The torque response over a half driveline sub-step; returns the delivered torque \[N m\].
    #[inline(always)]
    pub fn step(&self, s: &mut EngineState<T>) -> T {
        let alpha = T::select(s.command.gt(s.air), self.alpha_up, self.alpha_down);
        s.air += alpha * (s.command - s.air);
        s.delivered = T::select(s.fuel_cut, -s.drag, s.air);
        s.delivered
    }
}
