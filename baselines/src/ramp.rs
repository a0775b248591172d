//! Open-loop current ramp, the simplest baseline: from the current at the dump edge of the
//! dead zone (the valve just starts to release oil) linearly down to the minimum current.

use env_core::{ControlInput, Controller, ControllerFactory, Error, Params, Result, Sensors};
use serde::{Deserialize, Serialize};

/// Settings of the ramp.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RampConfig {
    /// Ramp duration \[s\].
    pub duration: f64,
    /// Start current \[A\]; `None` = the dump edge of the dead zone (static spool model).
    pub start_current: Option<f64>,
}

impl Default for RampConfig {
    fn default() -> Self {
        Self {
            duration: 0.5,
            start_current: None,
        }
    }
}

/// The ramp of one env.
#[derive(Debug, Clone)]
pub struct Ramp {
    duration: f64,
    start: f64,
    end: f64,
}

impl Ramp {
    /// A ramp for nominal `params`.
    pub fn new(params: &Params, cfg: RampConfig) -> Self {
        let v = &params.valve;
        let edge = (v.preload + v.spring_rate * v.dump_overlap) / params.solenoid.force_constant;
        Self {
            duration: cfg.duration,
            start: cfg.start_current.unwrap_or(edge),
            end: params.solenoid.current_min,
        }
    }
}

impl Controller for Ramp {
    fn reset(&mut self, _sensors: &Sensors) {}

    fn current(&mut self, input: &ControlInput<'_>) -> f64 {
        let tau = (input.sensors.t / self.duration).clamp(0.0, 1.0);
        self.start + (self.end - self.start) * tau
    }

    /// The ramp has no state: `null`.
    fn snapshot(&self) -> serde_json::Value {
        serde_json::Value::Null
    }

    fn restore(&mut self, state: &serde_json::Value) -> Result<()> {
        if state.is_null() {
            Ok(())
        } else {
            Err(Error::input(
                "snapshot.controller",
                "the ramp's state is null",
            ))
        }
    }
}

/// Builds [`Ramp`] controllers.
#[derive(Debug, Clone, Copy, Default)]
pub struct RampFactory(pub RampConfig);

impl ControllerFactory for RampFactory {
    fn build(&self, nominal: &Params, _control_period: f64) -> Result<Box<dyn Controller>> {
        Ok(Box::new(Ramp::new(nominal, self.0)))
    }
}

impl crate::settings::Settings for RampConfig {
    fn check(&self, v: &mut env_core::error::Validator) {
        v.positive("duration", self.duration);
        if let Some(i) = self.start_current {
            v.finite("start_current", i);
        }
    }
}
