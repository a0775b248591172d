//! The controller interface: what a baseline (or any native policy) sees and returns.
//!
//! Controllers are built from the *nominal* parameters the environment was configured with,
//! never from the randomised plant they drive: a model-based baseline must cope with the
//! mismatch, as it would on a real car.

use crate::error::Result;
use crate::plant::PlantState;
use crate::scenario::params::Params;

pub use super::sensors::Sensors;

/// Input of a controller for one control period.
#[derive(Debug, Clone, Copy)]
pub struct ControlInput<'a> {
    /// The measured signals.
    pub sensors: &'a Sensors,
    /// The true plant state, only with the `full` observation set (privileged control).
    pub state: Option<&'a PlantState>,
}

/// A feedback law giving the coil current each control period.
pub trait Controller: Send {
    /// Prepares for a new episode that starts from `sensors`.
    fn reset(&mut self, sensors: &Sensors);
    /// Coil current command \[A\] for the coming period (the environment clips it to the range).
    fn current(&mut self, input: &ControlInput<'_>) -> f64;
    /// The clamp-load reference `n_cd` \[N\] of the last command, if the controller tracks one.
    fn desired_clamp_load(&self) -> Option<f64> {
        None
    }
    /// The controller's internal state (what [`Controller::reset`] and
    /// [`Controller::current`] change), for environment snapshots. Default: `null`.
    fn snapshot(&self) -> serde_json::Value {
        serde_json::Value::Null
    }
    /// Resumes from a state of [`Controller::snapshot`]; on error the controller is unchanged.
    /// Default: refuses, so that a stateful controller that does not implement the pair cannot
    /// be restored silently wrong.
    fn restore(&mut self, _state: &serde_json::Value) -> Result<()> {
        Err(crate::error::Error::input(
            "snapshot.controller",
            "this controller does not support snapshots",
        ))
    }
}

/// Builds one controller per environment.
pub trait ControllerFactory: Send + Sync {
    /// A controller for a plant with nominal parameters `nominal`, run every `control_period` \[s\].
    fn build(&self, nominal: &Params, control_period: f64) -> Result<Box<dyn Controller>>;
}
