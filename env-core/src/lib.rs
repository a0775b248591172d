//! # env-core
//!
//! The reference simulator of an electrohydraulically actuated dry clutch (the model of
//! `docs/MODEL.md`), in four layers, each a folder that imports only the ones below it:
//!
//! - [`parts`]: one module per physical part, each with its parameters (units, defaults,
//!   provenance), state and step, over the number types and tables of [`numeric`];
//! - [`scenario`]: the parameters of a plant assembled from its parts', the tasks, the seeded
//!   domain randomisation and the current profiles;
//! - [`plant`]: the whole chain stepped over a control period (state table, model and starting
//!   state, integrator, settled chain, lane groups) and a struct-of-arrays batch of N plants
//!   stepped in parallel, reproducible bit for bit ([`plant::batch`]);
//! - [`env`](mod@env): the environment rules (episode, action map, reward, sensors, spaces) of
//!   [`VecEnv`], with the episode's [`metrics`] and costs below it.
//!
//! Signal chain: solenoid → valve (spool, orifices) → line → actuator (chamber, bearing,
//! Belleville hysteresis) → plate (clamp load) → friction → driveline; the engine and the TCU's
//! torque management feed the flywheel (docs/MODEL.md §6, opt-in: the default engine holds its
//! torque as the paper's bench); the lining's two-node heat model takes the dissipated energy
//! and fades `μ`.
#![warn(missing_docs)]

pub mod declare;
pub mod env;
pub mod error;
pub mod metrics;
pub mod names;
pub mod numeric;
pub mod parts;
pub mod plant;
pub mod rng;
pub mod scenario;

// The modules under their former flat paths (`env_core::params`, `env_core::line`, ...), which
// the fronts and the docs name.
pub use env::{controller, spec};
pub use numeric::{lanes, table};
pub use parts::{
    actuator, driveline, engine, fluid, friction, line, plate, solenoid, tcu, thermal, valve,
};
pub use plant::batch;
pub use scenario::{params, randomization};

/// Coil-current profiles ([`scenario::profile`]) and the open-loop runs under them
/// ([`plant::open_loop`]).
pub mod profile {
    pub use crate::plant::open_loop::*;
    pub use crate::scenario::profile::*;
}

pub use batch::{Batch, BatchSnapshot};
pub use controller::{ControlInput, Controller, ControllerFactory};
pub use env::{
    ActionMap, ActionMode, AutoReset, EnvConfig, EnvSnapshot, EpisodeSummary, Failure, Seeds,
    Sensors, StepOutputs, VecEnv,
};
pub use error::{Error, Result};
pub use metrics::EngagementMetrics;
pub use params::Params;
pub use plant::{ChainStep, PlantModel, PlantState};
pub use randomization::Randomization;
