//! The paper's backstepping controller (docs/MODEL.md eqs. 19-29).
//!
//! Reference: an approach in bearing position (open → kiss point), then the clamp-load ramp
//! `n_cd(t)` ([`crate::trajectory`]). During the ramp, `n_cd → x_c2d` \[19\] → bearing force
//! `f_bd` holding it (plate at rest) → `x_c1d` by inverting the mean Belleville curve \[20\] on
//! the branch nearest to the measured position; derivatives by the chain rule through the
//! analytic `ṅ_cd, n̈_cd`. Then three loops:
//!
//! - position \[21\]: `e_x = x_c1 − x_c1d`, `v_c1d = ẋ_c1d − k_x·e_x`;
//! - velocity \[24\], derived with the *velocity* error (the printed eq. 24 uses the position
//!   error, which does not give the claimed error dynamics \[25\]):
//!   `p_2cd = (m_c1·(v̇_c1d − k_v·e_v − λ·e_x) + b_c1·v_c1 + f̂_b)/A_c`, with
//!   `λ = k_x·k_v` weighting `e_x` in `V = ½λe_x² + ½e_v²`, so `V̇ = −λk_x e_x² − k_v e_v²`;
//!   `f̂_b` is the mean curve (eq. 18) plus the half band in the direction of `v_c1d`, which
//!   compensates the hysteresis (a departure from the paper's control model: without it the
//!   band, ±2 bar of chamber pressure, holds the bearing against the small inertial forces
//!   the loop commands);
//! - pressure \[27\]: `q_2cd = V/β·(ṗ_2cd − k_p·e_p − (m_c1·k_v²/A_c)·e_v) + A_c·v_c1d`, where
//!   `ṗ_2cd` is the analytic feed-forward part `(m_c1·x⃛_c1d + b_c1·ẍ_c1d + f_b'·ẋ_c1d)/A_c`.
//!   The paper cancels the piston flow with the measured `A_c·v_c1`; we feed the *desired*
//!   `A_c·v_c1d` forward instead. With the measured velocity every litre the piston needs
//!   must come from the pressure term, whose gain `V/β·k_p` is tiny (`V/β` ≈ 1.6·10⁻¹⁴ m³/Pa)
//!   and cannot grow past `k_p·T < 1` in a loop sampled every `T`; with the desired velocity
//!   the valve flow moves the piston at the speed the position loop asks for (the classical
//!   flow control of a hydraulic cylinder), and the pressure term only trims;
//!
//! then the pipeline inverse → `(q_1d, p_1d)`, the orifice inverse → `x_vd` \[29\] and the
//! static spool with flow force → `i_cd` \[17\], saturated to the current range. Once the ramp
//! is complete the valve dumps (minimum current), which holds the full clamp load.
//!
//! Signals: the bearing position and chamber pressure are measured; the bearing velocity is
//! taken from the true state with the `full` observation set, otherwise estimated by
//! [`crate::estimator::VelocityObserver`] from the position. The line flows and `p_1` are not
//! needed: the pipeline inverse works from the reference.

use crate::control_model::ControlModel;
use crate::estimator::VelocityObserver;
use crate::trajectory::{Shape, Transition};
use env_core::params::Task;
use env_core::{ControlInput, Controller, ControllerFactory, Error, Params, Result, Sensors};
use serde::{Deserialize, Serialize};

/// Settings of the backstepping baseline.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BacksteppingConfig {
    /// Duration of the approach from the initial bearing position to the kiss point \[s\].
    pub approach_time: f64,
    /// Duration of the clamp-load ramp from 0 to the full load \[s\].
    pub ramp_time: f64,
    /// Shape of the approach and of the clamp-load ramp.
    pub shape: Shape,
    /// `k_x` \[1/s\], position loop gain.
    pub k_x: f64,
    /// `k_v` \[1/s\], velocity loop gain.
    pub k_v: f64,
    /// `k_p` \[1/s\], pressure loop gain.
    pub k_p: f64,
    /// Bandwidth of the velocity observer \[rad/s\].
    pub observer_bandwidth: f64,
    /// Valve flow below which the dead-zone inverse is linear \[m³/s\].
    pub dead_zone_blend: f64,
    /// Desired bearing speed at which the hysteresis compensation is complete \[m/s\].
    pub hysteresis_speed: f64,
}

impl Default for BacksteppingConfig {
    fn default() -> Self {
        Self {
            approach_time: 0.12,
            ramp_time: 0.3,
            shape: Shape::Septic,
            k_x: 40.0,
            k_v: 120.0,
            k_p: 300.0,
            observer_bandwidth: 250.0,
            dead_zone_blend: 1e-8,
            hysteresis_speed: 1e-3,
        }
    }
}

impl BacksteppingConfig {
    /// The settings for a task: the defaults, with the task's take-up (approach and ramp
    /// times) where its preset has one (the `launch`: see [`Task::preset`]).
    pub fn for_task(task: Task) -> Self {
        match task.preset().take_up {
            Some(t) => Self {
                approach_time: t.approach_time,
                ramp_time: t.ramp_time,
                ..Self::default()
            },
            None => Self::default(),
        }
    }
}

/// The references of one control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    /// `x_c1d, ẋ_c1d, ẍ_c1d, x⃛_c1d`.
    pub position: [f64; 4],
    /// `n_cd` \[N\] during the ramp.
    pub clamp_load: Option<f64>,
}

/// What [`Backstepping`] changes while it runs (its snapshot).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct BacksteppingState {
    observer: (f64, f64),
    approach_from: f64,
    approach_to: f64,
    last_ref: Option<f64>,
}

/// The backstepping controller of one env.
#[derive(Debug, Clone)]
pub struct Backstepping {
    cfg: BacksteppingConfig,
    model: ControlModel,
    observer: VelocityObserver,
    approach: Transition,
    ramp: Transition,
    last_ref: Option<f64>,
}

impl Backstepping {
    /// A controller for nominal `params` run every `period` \[s\].
    pub fn new(params: &Params, period: f64, cfg: BacksteppingConfig) -> Self {
        let model = ControlModel::new(params);
        let full = model.plate().clamp_load(model.plate().equilibrium(0.0));
        Self {
            observer: VelocityObserver::new(cfg.observer_bandwidth, period),
            approach: Transition {
                start: 0.0,
                duration: cfg.approach_time,
                from: 0.0,
                to: 0.0,
                shape: cfg.shape,
            },
            ramp: Transition {
                start: cfg.approach_time,
                duration: cfg.ramp_time,
                from: 0.0,
                to: full,
                shape: cfg.shape,
            },
            model,
            cfg,
            last_ref: None,
        }
    }

    /// The controller's plant model.
    pub fn model(&self) -> &ControlModel {
        &self.model
    }

    /// Bearing position of the kiss point on the mean curve \[m\].
    pub fn kiss_position(&self) -> f64 {
        let (f, _) = self.model.bearing_force_for_load(0.0);
        self.model.invert_belleville(f, 0.0).unwrap_or(0.0)
    }

    /// References at time `t` with the bearing at `x` \[m\] (for the branch choice).
    pub fn reference(&self, t: f64, x: f64) -> Reference {
        if t < self.approach.end() {
            return Reference {
                position: self.approach.eval(t),
                clamp_load: None,
            };
        }
        let [n, dn, ddn, _] = self.ramp.eval(t);
        self.reference_for_load([n, dn, ddn], x)
    }

    /// End of the approach to the kiss point \[s\].
    pub fn approach_end(&self) -> f64 {
        self.approach.end()
    }

    /// The full clamp load of the controller's plate model \[N\].
    pub fn full_clamp_load(&self) -> f64 {
        self.ramp.to
    }

    /// Position references for the clamp-load reference `n_cd, ṅ_cd, n̈_cd` with the bearing
    /// at `x` \[m\]: `n_cd → x_c2d` \[19\] → `f_bd` → `x_c1d` \[20\], derivatives by the chain
    /// rule (for other controllers that set the clamp load, e.g. [`crate::slip_control`]).
    pub fn reference_for_load(&self, load: [f64; 3], x: f64) -> Reference {
        let [n, dn, ddn] = load;
        let (f, df_dn) = self.model.bearing_force_for_load(n);
        let xd = self.model.invert_belleville(f, x).unwrap_or(0.0);
        let [_, b1, b2] = self.model.belleville.eval(xd);
        let b1 = if b1.abs() < 1e3 {
            1e3f64.copysign(b1)
        } else {
            b1
        };
        let (df, ddf) = (df_dn * dn, df_dn * ddn);
        let v = df / b1;
        let a = (ddf - b2 * v * v) / b1;
        Reference {
            position: [xd, v, a, 0.0],
            clamp_load: Some(n),
        }
    }

    /// Holds the clamp load: the minimum current (the valve dumps), updating the observer.
    pub fn hold(&mut self, input: &ControlInput<'_>) -> f64 {
        self.observer.update(input.sensors.x_c1);
        self.last_ref = Some(self.ramp.to);
        self.model.params.solenoid.current_min
    }

    /// The current that tracks the references `r` through the position, velocity and
    /// pressure loops and the hydraulic inverses (module docs); updates the observer.
    pub fn track(&mut self, input: &ControlInput<'_>, r: &Reference) -> f64 {
        let s = input.sensors;
        let v_est = self.observer.update(s.x_c1);
        let p = &self.model.params;
        let i_min = p.solenoid.current_min;
        let v = input.state.map_or(v_est, |st| st.v_c1);
        let x = s.x_c1;
        self.last_ref = r.clamp_load;
        let [xd, dxd, ddxd, dddxd] = r.position;
        let a = &p.actuator;
        let (m, b, area) = (a.bearing_mass, a.bearing_damping, a.piston_area);
        let (kx, kv, kp) = (self.cfg.k_x, self.cfg.k_v, self.cfg.k_p);
        // Position and velocity loops.
        let e_x = x - xd;
        let v_d = dxd - kx * e_x;
        let e_v = v - v_d;
        let dv_d = ddxd - kx * (v - dxd);
        // Belleville force: the mean curve plus the hysteresis band in the direction the
        // bearing is asked to move (the band acts like dry friction, ±143 N at 9 mm, far
        // more than the bearing's inertial forces, so the mean curve alone leaves it stuck).
        let [f_mean, _, _] = self.model.belleville.eval(x);
        let direction = (v_d / self.cfg.hysteresis_speed).clamp(-1.0, 1.0);
        let f_b = f_mean + direction * self.model.half_band(x);
        let p_2d = (m * (dv_d - kv * e_v - kx * kv * e_x) + b * v + f_b) / area;
        // Pressure loop.
        let [_, f_b1, _] = self.model.belleville.eval(xd);
        let dp_2d = (m * dddxd + b * ddxd + f_b1 * dxd) / area;
        let e_p = s.p_2 - p_2d;
        let volume = a.dead_volume + area * x.max(0.0);
        let beta = p.fluid.chamber_bulk_modulus;
        let q_2d = volume / beta * (dp_2d - kp * e_p - m * kv * kv / area * e_v) + area * v_d;
        // Pipeline, orifice and spool inverses.
        let (q_1d, p_1d) = self.model.invert_line(q_2d, s.p_2, dp_2d);
        let x_vd = self
            .model
            .invert_orifice(q_1d, p_1d, self.cfg.dead_zone_blend);
        self.model
            .current_for_spool(x_vd, p_1d)
            .clamp(i_min, p.solenoid.current_max)
    }
}

impl Controller for Backstepping {
    fn reset(&mut self, sensors: &Sensors) {
        self.observer.reset(sensors.x_c1);
        self.approach = Transition {
            start: 0.0,
            duration: self.cfg.approach_time,
            from: sensors.x_c1,
            to: self.kiss_position(),
            shape: self.cfg.shape,
        };
        self.last_ref = None;
    }

    fn current(&mut self, input: &ControlInput<'_>) -> f64 {
        let s = input.sensors;
        if s.t >= self.ramp.end() {
            return self.hold(input);
        }
        let r = self.reference(s.t, s.x_c1);
        self.track(input, &r)
    }

    fn desired_clamp_load(&self) -> Option<f64> {
        self.last_ref
    }

    fn snapshot(&self) -> serde_json::Value {
        serde_json::to_value(BacksteppingState {
            observer: self.observer.state(),
            approach_from: self.approach.from,
            approach_to: self.approach.to,
            last_ref: self.last_ref,
        })
        .expect("state serialises")
    }

    fn restore(&mut self, state: &serde_json::Value) -> Result<()> {
        let s: BacksteppingState = serde_json::from_value(state.clone())
            .map_err(|e| Error::input("snapshot.controller", format!("backstepping state: {e}")))?;
        self.observer.set_state(s.observer);
        self.approach.from = s.approach_from;
        self.approach.to = s.approach_to;
        self.last_ref = s.last_ref;
        Ok(())
    }
}

/// Builds [`Backstepping`] controllers.
#[derive(Debug, Clone, Copy, Default)]
pub struct BacksteppingFactory(pub BacksteppingConfig);

impl ControllerFactory for BacksteppingFactory {
    fn build(&self, nominal: &Params, control_period: f64) -> Result<Box<dyn Controller>> {
        Ok(Box::new(Backstepping::new(nominal, control_period, self.0)))
    }
}

/// Builds [`Backstepping`] controllers with the settings of the nominal plant's task
/// ([`BacksteppingConfig::for_task`]) overlaid by `settings` (a JSON object of any subset of
/// the fields, or `null`); the baseline named `backstepping`.
#[derive(Debug, Clone, Default)]
pub struct TaskBacksteppingFactory {
    /// The settings laid over the task's (validated by [`TaskBacksteppingFactory::new`]).
    settings: serde_json::Value,
    /// The name of the settings in errors.
    field: String,
}

impl TaskBacksteppingFactory {
    /// A factory with `settings` over each task's defaults; errors are named `{field}.…`.
    pub fn new(settings: &serde_json::Value, field: &str) -> Result<Self> {
        crate::settings::overlay(&BacksteppingConfig::default(), settings, field)?;
        Ok(Self {
            settings: settings.clone(),
            field: field.into(),
        })
    }

    /// The settings this factory uses for `task`.
    pub fn config(&self, task: Task) -> Result<BacksteppingConfig> {
        crate::settings::overlay(
            &BacksteppingConfig::for_task(task),
            &self.settings,
            &self.field,
        )
    }
}

impl ControllerFactory for TaskBacksteppingFactory {
    fn build(&self, nominal: &Params, control_period: f64) -> Result<Box<dyn Controller>> {
        let cfg = self.config(nominal.scenario.task)?;
        Ok(Box::new(Backstepping::new(nominal, control_period, cfg)))
    }
}

impl crate::settings::Settings for BacksteppingConfig {
    fn check(&self, v: &mut env_core::error::Validator) {
        v.non_negative("approach_time", self.approach_time);
        for (name, x) in [
            ("ramp_time", self.ramp_time),
            ("k_x", self.k_x),
            ("k_v", self.k_v),
            ("k_p", self.k_p),
            ("observer_bandwidth", self.observer_bandwidth),
            ("dead_zone_blend", self.dead_zone_blend),
            ("hysteresis_speed", self.hysteresis_speed),
        ] {
            v.positive(name, x);
        }
    }
}
