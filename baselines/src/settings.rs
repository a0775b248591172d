//! Baseline settings from JSON: a settings object laid over a baseline's defaults and
//! validated into its typed settings struct, with errors that name the field (so that a
//! tuner, the residual mode and the Python policies can run any setting).

use env_core::error::Validator;
use env_core::{Error, Result};
use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::Value;

/// A baseline's settings struct.
pub trait Settings: Serialize + DeserializeOwned + Clone {
    /// Records every bad value in `v`.
    fn check(&self, v: &mut Validator);
}

/// `settings` (a JSON object of any subset of the fields, or `null` for none) laid over
/// `base`, then checked; errors are named `{field}.{name}` (e.g. `residual_settings.k_x`).
pub fn overlay<T: Settings>(base: &T, settings: &Value, field: &str) -> Result<T> {
    let over = match settings {
        Value::Null => return Ok(base.clone()),
        Value::Object(o) => o,
        other => {
            return Err(Error::input(
                field,
                format!("{other}: must be an object of settings (or null)"),
            ))
        }
    };
    let Value::Object(mut merged) = serde_json::to_value(base).expect("settings serialise") else {
        unreachable!("settings are structs")
    };
    for (key, value) in over {
        if !merged.contains_key(key) {
            let known: Vec<&str> = merged.keys().map(String::as_str).collect();
            return Err(Error::input(
                format!("{field}.{key}"),
                format!("unknown setting (known: {})", known.join(", ")),
            ));
        }
        // One key at a time, so that a bad value is named by its own key.
        let mut one = serde_json::to_value(base).expect("settings serialise");
        one[key] = value.clone();
        serde_json::from_value::<T>(one)
            .map_err(|e| Error::input(format!("{field}.{key}"), format!("{value}: {e}")))?;
        merged.insert(key.clone(), value.clone());
    }
    let out: T = serde_json::from_value(Value::Object(merged))
        .map_err(|e| Error::input(field, e.to_string()))?;
    let mut v = Validator::new();
    v.scope(field, |v| out.check(v));
    v.finish()?;
    Ok(out)
}
