//! The transmission control unit's torque management around the engagement (docs/MODEL.md §6),
//! run once per control period: it turns the driver's demand into the engine's torque
//! request ([`TorqueManagementParams`] documents the phases and the ramp).

use super::engine::Engine;
use crate::declare::{parameters, range, ANY};

parameters! {
    /// The TCU's torque management around the engagement (docs/MODEL.md §6), evaluated once per control
    /// period; used by the map engine only. The driver's demand is a pedal position `d` in
    /// \[0, 1\] between closed throttle and full load: `T_d = d·T_max(ω_e) − (1 − d)·T_f(ω_e)`.
    ///
    /// With `intervention`, the request is `cut_torque` while the clutch is open before lock-up
    /// (`n_c = 0`), `sync_torque` while it slips under load, and after the TCU has seen lock-up
    /// (`|ω_rel| < lock_slip` held `lock_hold`) it ramps linearly from the request at lock-up to
    /// the driver's demand over `restore_time`. Without it, the request is the driver's demand.
    /// Requests below `−T_f` ask for no fuel: the engine delivers its drag.
    pub struct TorqueManagementParams {
        /// Torque intervention on (cut, synchronising request, restoration). Default true.
        intervention: bool = true, "–",
            ANY;
        /// Request while the clutch is open before lock-up \[N m\]. Default −30 (R: a fuel cut,
        /// below the drag at every speed).
        cut_torque: f64 = -30.0, "R",
            range(-1000.0, 1000.0, "N m", "default -30");
        /// Request while the clutch slips under load before lock-up \[N m\]. Default −30 (R: an
        /// upshift pulls the engine down, so the request stays low).
        sync_torque: f64 = -30.0, "R",
            range(-1000.0, 1000.0, "N m", "default -30");
        /// Slip below which the TCU counts the clutch as locked \[rad/s\]. Default 1 (R).
        lock_slip: f64 = 1.0, "R",
            range(1e-3, 50.0, "rad/s", "default 1");
        /// How long the slip must stay below `lock_slip` \[s\]. Default 0.05 (R).
        lock_hold: f64 = 0.05, "R",
            range(0.0, 2.0, "s", "default 0.05");
        /// Duration of the restoration ramp to the driver's demand after lock-up \[s\].
        /// Default 0.25 (R: 0.2-0.3 s).
        restore_time: f64 = 0.25, "R",
            range(0.0, 5.0, "s", "default 0.25 (0.2-0.3 s)");
    }
}

/// The TCU's evolving values (stored in the plant state).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TcuState {
    /// How long the slip has been below the lock threshold \[s\] (until lock-up is confirmed).
    pub lock_time: f64,
    /// Time since the TCU confirmed lock-up \[s\]; negative before.
    pub since_lock: f64,
    /// The request when lock-up was confirmed \[N m\] (start of the restoration ramp).
    pub ramp_from: f64,
}

impl Default for TcuState {
    fn default() -> Self {
        Self {
            lock_time: 0.0,
            since_lock: -1.0,
            ramp_from: 0.0,
        }
    }
}

/// The torque management with the scenario's demand.
#[derive(Debug, Clone, PartialEq)]
pub struct Tcu {
    p: TorqueManagementParams,
    demand: f64,
    rise_time: f64,
}

/// What the TCU reads each period.
#[derive(Debug, Clone, Copy)]
pub struct TcuInput {
    /// Time at the start of the period \[s\].
    pub t: f64,
    /// `ω_rel` \[rad/s\].
    pub slip: f64,
    /// `n_c` \[N\].
    pub clamp_load: f64,
    /// `ω_e` \[rad/s\].
    pub omega_e: f64,
}

impl Tcu {
    /// The TCU of `p` under the driver's `demand` \[-\], reached over `rise_time` \[s\]
    /// (`scenario.demand`, `scenario.demand_rise_time`).
    pub fn new(p: &TorqueManagementParams, demand: f64, rise_time: f64) -> Self {
        Self {
            p: p.clone(),
            demand,
            rise_time,
        }
    }

    /// The pedal position at time `t` \[s\].
    #[inline]
    pub fn pedal(&self, t: f64) -> f64 {
        if self.rise_time > 0.0 {
            self.demand * (t / self.rise_time).clamp(0.0, 1.0)
        } else {
            self.demand
        }
    }

    /// The torque request \[N m\] for the period starting at `x.t`, lasting `dt` \[s\]; updates
    /// the lock-up detection and the restoration ramp.
    pub fn request(&self, s: &mut TcuState, x: &TcuInput, engine: &Engine, dt: f64) -> f64 {
        let demand = engine.demand_torque(self.pedal(x.t), x.omega_e);
        if !self.p.intervention {
            return demand;
        }
        if s.since_lock >= 0.0 {
            s.since_lock += dt;
            let k = if self.p.restore_time > 0.0 {
                (s.since_lock / self.p.restore_time).min(1.0)
            } else {
                1.0
            };
            return s.ramp_from + k * (demand - s.ramp_from);
        }
        let before = if x.clamp_load > 0.0 {
            self.p.sync_torque
        } else {
            self.p.cut_torque
        };
        if x.slip.abs() < self.p.lock_slip {
            s.lock_time += dt;
            if s.lock_time >= self.p.lock_hold - 1e-12 {
                s.since_lock = 0.0;
                // Ramp from what the engine is asked for now (no faster than the cut allows).
                s.ramp_from = before.max(-engine.drag(x.omega_e));
            }
        } else {
            s.lock_time = 0.0;
        }
        before
    }
}
