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
