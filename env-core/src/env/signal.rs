//! One entry of an observation or action space: the record every front builds its spaces from.

use serde::{Deserialize, Serialize};

/// One observation or action entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Signal {
    /// Name (docs/MODEL.md symbol).
    pub name: String,
    /// Unit of the scaled entry.
    pub unit: String,
    /// SI value per unit of the entry.
    pub scale: f64,
    /// Lower bound of the entry.
    pub low: f64,
    /// Upper bound of the entry.
    pub high: f64,
}

impl Signal {
    /// The entry over the largest magnitude of its bounds, so that it lies in \[−1, 1\]
    /// (`observation_scale = "bounds"`): the unit becomes that many of the old one
    /// (`100 × bar`, `20 × 100 rad/s`).
    pub fn over_bounds(self) -> Self {
        let k = self.low.abs().max(self.high.abs());
        Self {
            unit: format!("{k} × {}", self.unit),
            scale: self.scale * k,
            low: self.low / k,
            high: self.high / k,
            name: self.name,
        }
    }
}
