//! # env-core
//!
//! The reference simulator of an electrohydraulically actuated dry clutch (the model of
//! `docs/MODEL.md`): parameters with units and provenance ([`params`]), one module per physical
//! part, a plant that steps the whole chain over a control period ([`plant`]), and a
//! struct-of-arrays batch of N plants stepped in parallel, reproducible bit for bit
//! ([`batch`]), with seeded domain randomisation ([`randomization`]).
//!
//! Signal chain: [`solenoid`] → [`valve`] (spool, orifices) → [`line`](mod@line) → [`actuator`]
//! (chamber, bearing, Belleville hysteresis) → [`plate`] (clamp load) → [`friction`] →
//! [`driveline`]; the engine ([`engine`]) and the TCU's torque management ([`tcu`]) feed the
//! flywheel (docs/MODEL.md §6, opt-in: the default engine holds its torque as the paper's bench);
//! the lining's two-node heat model ([`thermal`]) takes the dissipated energy and fades `μ`.
#![warn(missing_docs)]

pub mod actuator;
pub mod batch;
pub mod controller;
pub mod driveline;
pub mod engine;
pub mod env;
pub mod error;
pub mod friction;
pub mod lanes;
pub mod line;
pub mod metrics;
pub mod names;
pub mod params;
pub mod plant;
pub mod plate;
pub mod plausible;
pub mod profile;
pub mod randomization;
pub mod rng;
mod simd;
pub mod solenoid;
pub mod spec;
pub mod table;
pub mod tcu;
pub mod thermal;
pub mod valve;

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
