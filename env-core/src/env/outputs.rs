//! What a step reports: per env ([`StepRow`], [`EpisodeSummary`]) and, for the fronts, the
//! whole vector as contiguous columns ([`StepOutputs`]) that each front encodes without
//! recomputing anything.

use super::reward::Failure;
use crate::metrics::{EngagementCost, EngagementMetrics};
use serde::{Deserialize, Serialize};

/// What an ended episode reports (Gymnasium's final info).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpisodeSummary {
    /// Engagement metrics.
    pub metrics: EngagementMetrics,
    /// The engagement cost `J` of the episode with the benchmark's weights
    /// ([`crate::metrics::CostWeights::default`], whatever the `reward` option), term by term;
    /// with the default reward, `episode_return = −cost.total`. Absent in older summaries.
    #[serde(default)]
    pub cost: EngagementCost,
    /// Whether it ended in a held, settled lock-up.
    pub success: bool,
    /// The failure, if any.
    pub failure: Option<Failure>,
    /// Undiscounted return.
    pub episode_return: f64,
    /// Number of steps.
    pub length: u64,
}

/// The outputs of one env's last step (or reset).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub(crate) struct StepRow {
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    pub summary: Option<EpisodeSummary>,
    /// Vehicle jerk \[m/s³\].
    pub jerk: f64,
    /// The residual baseline's current \[A\].
    pub base_current: Option<f64>,
    /// The residual baseline's clamp-load reference `n_cd` \[N\].
    pub base_clamp_load: Option<f64>,
    /// The env was autoreset at the start of this step instead of stepping.
    pub reset_in_step: bool,
}

impl Default for StepRow {
    fn default() -> Self {
        Self {
            reward: 0.0,
            terminated: false,
            truncated: false,
            summary: None,
            jerk: 0.0,
            base_current: None,
            base_clamp_load: None,
            reset_in_step: false,
        }
    }
}

/// The outputs of the last step (or reset) of every env, as columns over the envs.
#[derive(Debug, Clone, Copy)]
pub struct StepOutputs<'a> {
    /// Number of envs.
    pub num_envs: usize,
    /// Observation length.
    pub obs_dim: usize,
    /// Observations, `num_envs × obs_dim`, row-major.
    pub observations: &'a [f32],
    /// Final observations of the envs whose episode ended (rows of the others are stale).
    pub final_observations: &'a [f32],
    /// Rewards.
    pub rewards: &'a [f64],
    /// Vehicle jerk \[m/s³\].
    pub jerk: &'a [f64],
    /// Residual mode: the baseline's current \[A\].
    pub base_current: Option<&'a [f64]>,
    /// Residual mode: the baseline's clamp-load reference `n_cd` \[N\] (NaN where it has none).
    pub clamp_load_ref: Option<&'a [f64]>,
    /// Terminated flags.
    pub terminated: &'a [bool],
    /// Truncated flags.
    pub truncated: &'a [bool],
    /// The envs autoreset at the start of this step instead of stepping (`next_step` mode:
    /// their action was ignored, their reward is 0 and their observation a first one).
    pub reset_in_step: &'a [bool],
    /// Summaries of the episodes that ended in this step.
    pub summaries: &'a [Option<EpisodeSummary>],
}

impl StepOutputs<'_> {
    /// Whether any episode ended in this step.
    pub fn any_done(&self) -> bool {
        self.terminated
            .iter()
            .zip(self.truncated)
            .any(|(a, b)| *a || *b)
    }

    /// Whether the per-step `column` (`jerk`, `base_current` or `clamp_load_ref`) holds every
    /// row: no env was autoreset in this step and no entry is NaN ("none"). The fronts then
    /// take it as it is, without a mask of their own.
    pub fn holds_every_row(&self, column: &[f64]) -> bool {
        !self.reset_in_step.iter().any(|&r| r) && !column.iter().any(|v| v.is_nan())
    }
}

/// The columns behind [`StepOutputs`], gathered from the envs' rows after every step.
#[derive(Debug, Clone, Default)]
pub(crate) struct Columns {
    pub obs: Vec<f32>,
    pub final_obs: Vec<f32>,
    pub rewards: Vec<f64>,
    pub jerk: Vec<f64>,
    pub base_current: Vec<f64>,
    pub clamp_load_ref: Vec<f64>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
    pub reset_in_step: Vec<bool>,
    pub summaries: Vec<Option<EpisodeSummary>>,
}

impl Columns {
    /// Columns for `n` envs of `dim` observation entries.
    pub fn new(n: usize, dim: usize) -> Self {
        Self {
            obs: vec![0.0; n * dim],
            final_obs: vec![0.0; n * dim],
            rewards: vec![0.0; n],
            jerk: vec![0.0; n],
            base_current: vec![f64::NAN; n],
            clamp_load_ref: vec![f64::NAN; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            reset_in_step: vec![false; n],
            summaries: vec![None; n],
        }
    }

    /// Copies env `i`'s row in (`obs` and, if its episode ended, `final_obs`).
    pub fn put(&mut self, i: usize, row: &StepRow, obs: &[f32], final_obs: &[f32]) {
        let dim = obs.len();
        self.obs[i * dim..(i + 1) * dim].copy_from_slice(obs);
        if row.terminated || row.truncated {
            self.final_obs[i * dim..(i + 1) * dim].copy_from_slice(final_obs);
        }
        self.rewards[i] = row.reward;
        self.jerk[i] = row.jerk;
        // NaN stands for "none" in the columns the fronts copy out.
        self.base_current[i] = row.base_current.unwrap_or(f64::NAN);
        self.clamp_load_ref[i] = row.base_clamp_load.unwrap_or(f64::NAN);
        self.terminated[i] = row.terminated;
        self.truncated[i] = row.truncated;
        self.reset_in_step[i] = row.reset_in_step;
        self.summaries[i] = row.summary;
    }

    /// The view; `residual` says whether the baseline columns exist.
    pub fn view(&self, dim: usize, residual: bool) -> StepOutputs<'_> {
        StepOutputs {
            num_envs: self.rewards.len(),
            obs_dim: dim,
            observations: &self.obs,
            final_observations: &self.final_obs,
            rewards: &self.rewards,
            jerk: &self.jerk,
            base_current: residual.then_some(&self.base_current[..]),
            clamp_load_ref: residual.then_some(&self.clamp_load_ref[..]),
            terminated: &self.terminated,
            truncated: &self.truncated,
            reset_in_step: &self.reset_in_step,
            summaries: &self.summaries,
        }
    }
}
