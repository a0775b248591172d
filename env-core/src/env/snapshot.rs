//! Snapshots: the complete, serialisable state of a [`VecEnv`](super::VecEnv).

use super::config::EnvConfig;
use super::slot::SlotState;
use crate::batch::BatchSnapshot;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Complete, serialisable state of a [`VecEnv`](super::VecEnv) (see
/// [`VecEnv::snapshot`](super::VecEnv::snapshot)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnvSnapshot {
    /// The configuration of the env it was taken from (a restore requires the same).
    pub config: EnvConfig,
    /// Plants and their states.
    pub batch: BatchSnapshot,
    pub(crate) slots: Vec<SlotSnapshot>,
}

/// One env: its episode state and its controller's (opaque to the env).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct SlotSnapshot {
    pub state: SlotState,
    pub controller: serde_json::Value,
}

impl EnvSnapshot {
    /// Number of envs.
    pub fn num_envs(&self) -> usize {
        self.slots.len()
    }

    /// JSON text (floats round-trip exactly).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("snapshot serialises")
    }

    /// Parses JSON text.
    pub fn from_json(text: &str) -> Result<Self> {
        serde_json::from_str(text).map_err(|e| Error::Parse {
            what: "environment snapshot".into(),
            message: e.to_string(),
        })
    }
}
