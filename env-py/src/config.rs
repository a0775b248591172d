//! Options: the JSON text that the Python layer builds from keyword arguments, parsed into an
//! [`EnvConfig`] with the failing option named by its dotted path. The environment validates
//! the configuration when it is built (once); what builds no environment calls
//! [`EnvConfig::validate`] itself.

use crate::error::{deserialize_option, BindError, BindResult};
use env_core::error::Error;
use env_core::{EnvConfig, Params};
use std::path::Path;

/// Parses `json` (any subset of the [`EnvConfig`] fields, laid over the preset of the `task`
/// it names, as every front does: [`env_core::env::with_task_preset`]); `params_path` (a
/// `.toml` or `.json` file, validated as it is read) replaces its `params`.
pub fn parse(json: &str, params_path: Option<&Path>) -> BindResult<EnvConfig> {
    let value: serde_json::Value =
        serde_json::from_str(json).map_err(|e| BindError::OptionValue {
            path: ".".into(),
            message: e.to_string(),
        })?;
    // The task first, through the same mapping as every option (the preset depends on it).
    if let Some(task) = value.get("task") {
        deserialize_option::<env_core::params::Task>(task, "task")?;
    }
    let value = env_core::env::with_task_preset(value)?;
    let mut config: EnvConfig = deserialize_option(&value, "")?;
    if let Some(path) = params_path {
        config.params = Params::from_file(path).map_err(params_error)?;
    }
    Ok(config)
}

/// A parameter error: field paths are relative to `params`, so name the option.
fn params_error(e: Error) -> BindError {
    match e {
        Error::InvalidParams(mut errors) => {
            for err in &mut errors {
                err.field = format!("params.{}", err.field);
            }
            BindError::from(Error::InvalidParams(errors))
        }
        other => BindError::about("params", other),
    }
}

/// The configuration as JSON (every field, defaults included).
pub fn to_json(config: &EnvConfig) -> String {
    serde_json::to_string(config).expect("EnvConfig serialises")
}

/// Parses a parameter set: JSON text of any subset of the [`Params`] fields, or a file.
pub fn parse_params(json: Option<&str>, path: Option<&Path>) -> BindResult<Params> {
    match (json, path) {
        (_, Some(p)) => Params::from_file(p).map_err(params_error),
        (Some(text), None) => {
            let value: serde_json::Value =
                serde_json::from_str(text).map_err(|e| BindError::OptionValue {
                    path: "params".into(),
                    message: e.to_string(),
                })?;
            let params: Params = deserialize_option(&value, "params")?;
            params.validate().map_err(params_error)?;
            Ok(params)
        }
        (None, None) => Ok(Params::default()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_task_brings_its_preset() {
        let c = parse(r#"{"task": "launch", "time_limit": 3.0}"#, None).unwrap();
        let preset = EnvConfig::for_task(env_core::params::Task::Launch);
        assert_eq!(c.params, preset.params);
        assert_eq!(c.time_limit, 3.0);
        assert_eq!(c.limits, preset.limits);
    }

    #[test]
    fn partial_options_keep_defaults() {
        let c = parse(r#"{"time_limit": 2.0, "reward": {"rms_jerk": 3}}"#, None).unwrap();
        assert_eq!(c.time_limit, 2.0);
        assert_eq!(c.reward.rms_jerk, 3.0);
        assert_eq!(c.reward.time, env_core::env::RewardWeights::default().time);
    }

    fn validation_error(json: &str) -> Vec<env_core::error::FieldError> {
        match parse(json, None).unwrap().validate().unwrap_err() {
            Error::InvalidParams(errs) => errs,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn params_errors_are_prefixed() {
        let errs = validation_error(r#"{"params": {"valve": {"spool_mass": -1}}}"#);
        assert_eq!(errs[0].field, "params.valve.spool_mass");
    }

    #[test]
    fn config_errors_name_the_field() {
        let errs = validation_error(r#"{"control_period": 5}"#);
        assert_eq!(errs[0].field, "control_period");
    }
}
