//! PI loop on the bearing position, a classical baseline.
//!
//! Reference: the approach of the backstepping baseline (open → kiss point), then a smooth
//! travel from the kiss point to the closed stop over `ramp_time` (the clamp load rises with
//! it through the plate's static map, but is not tracked). Output: the dead-zone centre
//! current plus the PI action, with the dead zone compensated by a jump to its edge (blended
//! linearly over `blend` \[A\] of action) and the integrator frozen while the output saturates.

use crate::control_model::ControlModel;
use crate::trajectory::{Shape, Transition};
use env_core::{ControlInput, Controller, ControllerFactory, Error, Params, Result, Sensors};
use serde::{Deserialize, Serialize};

/// Settings of the PI loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PiConfig {
    /// Approach duration \[s\].
    pub approach_time: f64,
    /// Duration of the travel from the kiss point to the closed stop \[s\].
    pub ramp_time: f64,
    /// Proportional gain \[A/m\].
    pub k_p: f64,
    /// Integral gain \[A/(m s)\].
    pub k_i: f64,
    /// Action over which the dead-zone compensation blends in \[A\].
    pub blend: f64,
}

impl Default for PiConfig {
    fn default() -> Self {
        Self {
            approach_time: 0.12,
            ramp_time: 0.3,
            k_p: 150.0,
            k_i: 1500.0,
            blend: 0.02,
        }
    }
}

/// What [`Pi`] changes while it runs (its snapshot).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PiState {
    approach_from: f64,
    integral: f64,
}

/// The PI loop of one env.
#[derive(Debug, Clone)]
pub struct Pi {
    cfg: PiConfig,
    period: f64,
    kiss: f64,
    centre: f64,
    half_dead_zone: f64,
    range: (f64, f64),
    approach: Transition,
    integral: f64,
}

impl Pi {
    /// A PI loop for nominal `params` run every `period` \[s\].
    pub fn new(params: &Params, period: f64, cfg: PiConfig) -> Self {
        let model = ControlModel::new(params);
        let (f, _) = model.bearing_force_for_load(0.0);
        let kiss = model.invert_belleville(f, 0.0).unwrap_or(0.0);
        let v = &params.valve;
        let k = params.solenoid.force_constant;
        let centre = (v.preload + v.spring_rate * 0.5 * (v.fill_overlap + v.dump_overlap)) / k;
        Self {
            cfg,
            period,
            kiss,
            centre,
            half_dead_zone: v.spring_rate * 0.5 * (v.fill_overlap - v.dump_overlap) / k,
            range: (params.solenoid.current_min, params.solenoid.current_max),
            approach: Transition {
                start: 0.0,
                duration: cfg.approach_time,
                from: 0.0,
                to: kiss,
                shape: Shape::Septic,
            },
            integral: 0.0,
        }
    }

    fn reference(&self, t: f64) -> f64 {
        if t < self.approach.end() {
            self.approach.eval(t)[0]
        } else {
            Transition {
                start: self.approach.end(),
                duration: self.cfg.ramp_time,
                from: self.kiss,
                to: 0.0,
                shape: Shape::Septic,
            }
            .eval(t)[0]
        }
    }
}

impl Controller for Pi {
    fn reset(&mut self, sensors: &Sensors) {
        self.approach.from = sensors.x_c1;
        self.integral = 0.0;
    }

    fn current(&mut self, input: &ControlInput<'_>) -> f64 {
        let s = input.sensors;
        // Bearing too far open (e > 0) needs oil out: less current.
        let e = s.x_c1 - self.reference(s.t);
        let u = -(self.cfg.k_p * e + self.cfg.k_i * self.integral);
        let jump = self.half_dead_zone * (u.abs() / self.cfg.blend).min(1.0);
        let raw = self.centre + u + jump.copysign(u);
        let out = raw.clamp(self.range.0, self.range.1);
        if out == raw {
            self.integral += e * self.period;
        }
        out
    }

    fn snapshot(&self) -> serde_json::Value {
        serde_json::to_value(PiState {
            approach_from: self.approach.from,
            integral: self.integral,
        })
        .expect("state serialises")
    }

    fn restore(&mut self, state: &serde_json::Value) -> Result<()> {
        let s: PiState = serde_json::from_value(state.clone())
            .map_err(|e| Error::input("snapshot.controller", format!("PI state: {e}")))?;
        self.approach.from = s.approach_from;
        self.integral = s.integral;
        Ok(())
    }
}

/// Builds [`Pi`] controllers.
#[derive(Debug, Clone, Copy, Default)]
pub struct PiFactory(pub PiConfig);

impl ControllerFactory for PiFactory {
    fn build(&self, nominal: &Params, control_period: f64) -> Result<Box<dyn Controller>> {
        Ok(Box::new(Pi::new(nominal, control_period, self.0)))
    }
}

impl crate::settings::Settings for PiConfig {
    fn check(&self, v: &mut env_core::error::Validator) {
        v.non_negative("approach_time", self.approach_time);
        v.positive("ramp_time", self.ramp_time);
        v.non_negative("k_p", self.k_p);
        v.non_negative("k_i", self.k_i);
        v.positive("blend", self.blend);
    }
}
