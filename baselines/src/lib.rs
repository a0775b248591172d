//! # baselines
//!
//! Baseline clutch controllers behind env-core's [`Controller`](env_core::Controller) trait:
//! the paper's backstepping controller ([`backstepping`]), an open-loop current ramp
//! ([`ramp`]) and a PI loop on bearing position ([`pi`]); the controller's plant model and
//! its inversions ([`control_model`]); and [`make_env`], which builds an environment with
//! the residual mode's baseline resolved by name, so that every front end gets it the same way.
#![warn(missing_docs)]

pub mod backstepping;
pub mod control_model;
pub mod estimator;
pub mod evaluation;
pub mod pi;
pub mod ramp;
pub mod settings;
pub mod slip_control;
pub mod trajectory;

use env_core::params::Task;
use env_core::{ControllerFactory, EnvConfig, Error, Result, VecEnv};

/// Names of the baselines.
pub const BASELINES: &[&str] = &["backstepping", "ramp", "pi", "slip_control"];

/// The factory of a baseline by name, with default settings.
pub fn factory(name: &str) -> Result<Box<dyn ControllerFactory>> {
    factory_with(name, &serde_json::Value::Null, "settings")
}

/// The factory of baseline `name` with `settings` (a JSON object of any subset of the fields
/// of its settings struct — [`backstepping::BacksteppingConfig`], [`ramp::RampConfig`],
/// [`pi::PiConfig`], [`slip_control::SlipControlConfig`] — or `null` for the defaults),
/// validated here; a bad setting is an error named `{field}.{setting}`.
pub fn factory_with(
    name: &str,
    settings: &serde_json::Value,
    field: &str,
) -> Result<Box<dyn ControllerFactory>> {
    use settings::overlay;
    match name {
        "backstepping" => Ok(Box::new(backstepping::TaskBacksteppingFactory::new(
            settings, field,
        )?)),
        "ramp" => Ok(Box::new(ramp::RampFactory(overlay(
            &ramp::RampConfig::default(),
            settings,
            field,
        )?))),
        "pi" => Ok(Box::new(pi::PiFactory(overlay(
            &pi::PiConfig::default(),
            settings,
            field,
        )?))),
        "slip_control" => Ok(Box::new(slip_control::SlipControlFactory::new(
            settings, field,
        )?)),
        other => Err(unknown_baseline(other)),
    }
}

/// The settings baseline `name` runs with on `task` when it is given none (its settings
/// struct's defaults for the task: the paper's settings of the benchmark), as a JSON object.
pub fn default_settings(name: &str, task: Task) -> Result<serde_json::Value> {
    let value = match name {
        "backstepping" => serde_json::to_value(backstepping::BacksteppingConfig::for_task(task)),
        "ramp" => serde_json::to_value(ramp::RampConfig::default()),
        "pi" => serde_json::to_value(pi::PiConfig::default()),
        "slip_control" => serde_json::to_value(slip_control::SlipControlConfig::default()),
        other => return Err(unknown_baseline(other)),
    };
    Ok(value.expect("settings serialise"))
}

fn unknown_baseline(name: &str) -> Error {
    Error::input(
        "controller",
        format!(
            "unknown baseline `{name}` (known: {})",
            BASELINES.join(", ")
        ),
    )
}

/// `num_envs` environments of `config`, with the residual baseline `config.residual_controller`.
pub fn make_env(config: EnvConfig, num_envs: usize, seed: u64) -> Result<VecEnv> {
    make_env_at(config, num_envs, seed, 0)
}

/// [`make_env`] as envs `stream_offset..` of a larger vector (see [`VecEnv::new_at`]).
pub fn make_env_at(
    config: EnvConfig,
    num_envs: usize,
    seed: u64,
    stream_offset: u64,
) -> Result<VecEnv> {
    if let Err(e) = factory(&config.residual_controller) {
        return Err(Error::input("residual_controller", e.to_string()));
    }
    let f = factory_with(
        &config.residual_controller,
        &config.residual_settings,
        "residual_settings",
    )?;
    VecEnv::new_at(config, num_envs, seed, stream_offset, Some(f.as_ref()))
}
