//! Names of enum values as every front spells them: their serde names, never a second table.

use crate::error::{Error, Result};
use serde::de::DeserializeOwned;
use serde::Serialize;

/// The serde name of a unit enum value (e.g. `AutoReset::NextStep` → `next_step`).
pub fn serde_name<T: Serialize>(value: &T) -> String {
    match serde_json::to_value(value) {
        Ok(serde_json::Value::String(s)) => s,
        other => panic!("serde_name of a value that is not a unit variant: {other:?}"),
    }
}

/// The unit enum value whose serde name is `name`; the error names `field` and lists the
/// valid names (serde's message).
pub fn parse_name<T: DeserializeOwned>(field: &str, name: &str) -> Result<T> {
    serde_json::from_value(serde_json::Value::String(name.into()))
        .map_err(|e| Error::input(field, e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::AutoReset;

    #[test]
    fn unit_variants_give_their_serde_names() {
        assert_eq!(serde_name(&AutoReset::SameStep), "same_step");
        let back: AutoReset = parse_name("autoreset", "same_step").unwrap();
        assert_eq!(back, AutoReset::SameStep);
        let e = parse_name::<AutoReset>("autoreset", "sometimes").unwrap_err();
        assert!(e.to_string().contains("next_step"), "{e}");
    }
}
