//! TCU slip control, what production AMT software does: the clutch torque is set from the
//! engine torque plus a synchronising torque that makes the slip follow a smooth reference to
//! zero, and the clamp load that carries that torque is tracked by the backstepping chain.
//!
//! Phases (times from the episode start):
//! 1. **approach** (`approach_time`): the backstepping approach to the kiss point;
//! 2. **synchronisation** (`sync_time`): with `ω_rel = ω_e − ω_g` (measured speeds) and the
//!    reference `ω_ref(t) = ω_rel(t₀)·(1 − s((t − t₀)/sync_time))` (`s` the settings'
//!    smoothstep), the engine side `J_e·ω̇_e = T_e − T_c` gives the clutch torque
//!    `T_cd = T̂_e − J_e·(ω̇_ref − k_slip·e − k_int·∫e)`, `e = ω_rel − ω_ref` (feed-forward of
//!    the engine torque and of the reference, feedback on slip). `T̂_e` is a disturbance
//!    observer of the engine torque, `T̂_e = J_e·ω̇_e + T̂_c` low-passed at
//!    `torque_observer_bandwidth` (the ECU's torque estimate, from the speeds and the clutch
//!    torque the controller commanded). The engine is not pulled below `min_engine_speed`:
//!    the reference slip is at least `min_engine_speed − ω_g` while it is positive (a launch
//!    waits for the vehicle to catch up). `T_cd` becomes a clamp load through the nominal
//!    friction model, `n_cd = T_cd/(σ·μ(ω_rel)·R)` (`σ` the sign of the initial slip),
//!    clipped to `[0, n_full]` and smoothed by a critically damped second-order filter of
//!    time constant `load_filter_time` (which gives `ṅ_cd, n̈_cd` for the chain);
//! 3. **closing** once `|ω_rel| < slip_band`, or when the reference has ended and the engine
//!    floor does not hold it: the clamp
//!    load goes smoothly from its value to the full load over `close_time` (the lock-up
//!    reserve), then the valve dumps (minimum current) as in the backstepping baseline.
//!
//! The clamp-load reference is tracked by [`Backstepping::track`] (position, velocity and
//! pressure loops and the hydraulic inverses), built with this controller's loop gains.

use crate::backstepping::{Backstepping, BacksteppingConfig};
use crate::trajectory::{smoothstep, Shape, Transition};
use env_core::error::Validator;
use env_core::params::Task;
use env_core::{ControlInput, Controller, ControllerFactory, Error, Params, Result, Sensors};
use serde::{Deserialize, Serialize};

/// Settings of the slip-control baseline.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SlipControlConfig {
    /// Duration of the approach to the kiss point \[s\]. Default 0.1.
    pub approach_time: f64,
    /// Duration of the slip reference from its initial value to zero \[s\]. Default 0.3.
    pub sync_time: f64,
    /// Shape of the approach and of the slip reference. Default septic.
    pub shape: Shape,
    /// `k_slip` \[1/s\], slip feedback gain. Default 15.
    pub k_slip: f64,
    /// `k_int` \[1/s²\], integral gain on the slip error. Default 50.
    pub k_int: f64,
    /// Bandwidth of the engine-torque observer \[rad/s\]. Default 40.
    pub torque_observer_bandwidth: f64,
    /// Time constant of the clamp-load reference filter \[s\]. Default 0.015.
    pub load_filter_time: f64,
    /// Duration of the closing to the full clamp load after synchronisation \[s\]. Default 0.1.
    pub close_time: f64,
    /// Slip below which synchronisation is complete \[rad/s\]. Default 2.
    pub slip_band: f64,
    /// Engine speed the slip reference does not pull the engine below \[rad/s\]. Default 110
    /// (≈ 1050 rpm, above the 84 rad/s idle set-point).
    pub min_engine_speed: f64,
    /// `k_x` \[1/s\] of the backstepping chain. Default 40.
    pub k_x: f64,
    /// `k_v` \[1/s\] of the backstepping chain. Default 120.
    pub k_v: f64,
    /// `k_p` \[1/s\] of the backstepping chain. Default 300.
    pub k_p: f64,
}

impl Default for SlipControlConfig {
    fn default() -> Self {
        let b = BacksteppingConfig::default();
        Self {
            approach_time: 0.1,
            sync_time: 0.3,
            shape: Shape::Septic,
            k_slip: 15.0,
            k_int: 50.0,
            torque_observer_bandwidth: 40.0,
            load_filter_time: 0.015,
            close_time: 0.1,
            slip_band: 2.0,
            min_engine_speed: 110.0,
            k_x: b.k_x,
            k_v: b.k_v,
            k_p: b.k_p,
        }
    }
}

impl crate::settings::Settings for SlipControlConfig {
    fn check(&self, v: &mut Validator) {
        v.non_negative("approach_time", self.approach_time);
        for (name, x) in [
            ("sync_time", self.sync_time),
            ("torque_observer_bandwidth", self.torque_observer_bandwidth),
            ("load_filter_time", self.load_filter_time),
            ("close_time", self.close_time),
            ("slip_band", self.slip_band),
            ("k_x", self.k_x),
            ("k_v", self.k_v),
            ("k_p", self.k_p),
        ] {
            v.positive(name, x);
        }
        v.non_negative("k_slip", self.k_slip);
        v.non_negative("k_int", self.k_int);
        v.finite("min_engine_speed", self.min_engine_speed);
    }
}

/// The slip controller of one env.
#[derive(Debug, Clone)]
pub struct SlipControl {
    cfg: SlipControlConfig,
    inner: Backstepping,
    period: f64,
    engine_inertia: f64,
    friction: env_core::params::FrictionParams,
    s: Running,
}

/// The running state (snapshot).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Running {
    slip_start: Option<f64>,
    last_omega_e: Option<f64>,
    torque_estimate: f64,
    clutch_torque: f64,
    integral: f64,
    load: f64,
    load_rate: f64,
    closing: Option<(f64, f64)>,
    /// The engine-speed floor set the last slip reference.
    floored: bool,
}

impl SlipControl {
    /// A controller for nominal `params` run every `period` \[s\].
    pub fn new(params: &Params, period: f64, cfg: SlipControlConfig) -> Self {
        let inner_cfg = BacksteppingConfig {
            approach_time: cfg.approach_time,
            shape: cfg.shape,
            k_x: cfg.k_x,
            k_v: cfg.k_v,
            k_p: cfg.k_p,
            ..BacksteppingConfig::default()
        };
        Self {
            cfg,
            inner: Backstepping::new(params, period, inner_cfg),
            period,
            engine_inertia: params.driveline.engine_inertia,
            friction: params.friction.clone(),
            s: Running::default(),
        }
    }

    /// The clamp load that carries the synchronising clutch torque \[N\] (unfiltered).
    fn demanded_load(&mut self, s: &Sensors) -> f64 {
        let st = &mut self.s;
        let slip = s.omega_e - s.omega_g;
        let (t0, start) = (
            self.inner.approach_end(),
            *st.slip_start.get_or_insert(slip),
        );
        let sign = if start >= 0.0 { 1.0 } else { -1.0 };
        let [r, dr, _, _] = smoothstep(self.cfg.shape, (s.t - t0) / self.cfg.sync_time);
        let (mut w_ref, mut dw_ref) = (start * (1.0 - r), -start * dr / self.cfg.sync_time);
        // Do not pull the engine below its floor (a launch waits for the vehicle).
        let floor = self.cfg.min_engine_speed - s.omega_g;
        st.floored = sign > 0.0 && w_ref < floor;
        if st.floored {
            (w_ref, dw_ref) = (floor, 0.0);
        }
        let e = slip - w_ref;
        st.integral += e * self.period;
        let j = self.engine_inertia;
        let torque =
            st.torque_estimate - j * (dw_ref - self.cfg.k_slip * e - self.cfg.k_int * st.integral);
        let mu_r = self.friction.mu(slip) * self.friction.radius;
        let full = self.inner.full_clamp_load();
        let load = (torque * sign / mu_r).clamp(0.0, full);
        // Anti-windup: the integral stops where the load saturates against it.
        if (load <= 0.0 && e * sign < 0.0) || (load >= full && e * sign > 0.0) {
            st.integral -= e * self.period;
        }
        st.clutch_torque = sign * mu_r * load;
        load
    }

    /// Updates the engine-torque observer from the measured engine speed.
    fn observe_engine(&mut self, s: &Sensors) {
        let st = &mut self.s;
        if let Some(last) = st.last_omega_e {
            let accel = (s.omega_e - last) / self.period;
            let raw = self.engine_inertia * accel + st.clutch_torque;
            let g = 1.0 - (-self.cfg.torque_observer_bandwidth * self.period).exp();
            st.torque_estimate += g * (raw - st.torque_estimate);
        }
        st.last_omega_e = Some(s.omega_e);
    }

    /// The filtered clamp-load reference `n_cd, ṅ_cd, n̈_cd` towards `target`.
    fn filter_load(&mut self, target: f64) -> [f64; 3] {
        // Critically damped: n̈ = (target − n)/τ² − 2ṅ/τ.
        let tau = self.cfg.load_filter_time;
        let st = &mut self.s;
        let acc = (target - st.load) / (tau * tau) - 2.0 * st.load_rate / tau;
        st.load_rate += acc * self.period;
        st.load += st.load_rate * self.period;
        [st.load, st.load_rate, acc]
    }
}

impl Controller for SlipControl {
    fn reset(&mut self, sensors: &Sensors) {
        self.inner.reset(sensors);
        self.s = Running::default();
    }

    fn current(&mut self, input: &ControlInput<'_>) -> f64 {
        let s = *input.sensors;
        self.observe_engine(&s);
        if s.t < self.inner.approach_end() {
            let r = self.inner.reference(s.t, s.x_c1);
            return self.inner.track(input, &r);
        }
        let slip = s.omega_e - s.omega_g;
        let t0 = self.inner.approach_end();
        // Closing once synchronised, or at the end of the reference unless the engine floor
        // holds it (a launch synchronises when the vehicle has caught up with the engine).
        let synchronised = self.s.slip_start.is_some() && slip.abs() < self.cfg.slip_band;
        let over = s.t >= t0 + self.cfg.sync_time && !self.s.floored;
        if self.s.closing.is_none() && (synchronised || over) {
            self.s.closing = Some((s.t, self.s.load));
        }
        let load = match self.s.closing {
            None => {
                let target = self.demanded_load(&s);
                self.filter_load(target)
            }
            Some((start, from)) => {
                let close = Transition {
                    start,
                    duration: self.cfg.close_time,
                    from,
                    to: self.inner.full_clamp_load(),
                    shape: self.cfg.shape,
                };
                if s.t >= close.end() {
                    return self.inner.hold(input);
                }
                let [n, dn, ddn, _] = close.eval(s.t);
                [n, dn, ddn]
            }
        };
        let r = self.inner.reference_for_load(load, s.x_c1);
        self.inner.track(input, &r)
    }

    fn desired_clamp_load(&self) -> Option<f64> {
        self.inner.desired_clamp_load()
    }

    fn snapshot(&self) -> serde_json::Value {
        serde_json::json!({"inner": self.inner.snapshot(), "slip": self.s})
    }

    fn restore(&mut self, state: &serde_json::Value) -> Result<()> {
        let slip: Running = serde_json::from_value(state["slip"].clone())
            .map_err(|e| Error::input("snapshot.controller", format!("slip-control state: {e}")))?;
        self.inner.restore(&state["inner"])?;
        self.s = slip;
        Ok(())
    }
}

/// Builds [`SlipControl`] controllers; the baseline named `slip_control`.
#[derive(Debug, Clone, Default)]
pub struct SlipControlFactory {
    settings: serde_json::Value,
    field: String,
}

impl SlipControlFactory {
    /// A factory with `settings` over each task's defaults; errors are named `{field}.…`.
    pub fn new(settings: &serde_json::Value, field: &str) -> Result<Self> {
        crate::settings::overlay(&SlipControlConfig::default(), settings, field)?;
        Ok(Self {
            settings: settings.clone(),
            field: field.into(),
        })
    }

    /// The settings this factory uses for `task` (the defaults are the same for every task).
    pub fn config(&self, _task: Task) -> Result<SlipControlConfig> {
        crate::settings::overlay(&SlipControlConfig::default(), &self.settings, &self.field)
    }
}

impl ControllerFactory for SlipControlFactory {
    fn build(&self, nominal: &Params, control_period: f64) -> Result<Box<dyn Controller>> {
        let cfg = self.config(nominal.scenario.task)?;
        Ok(Box::new(SlipControl::new(nominal, control_period, cfg)))
    }
}
