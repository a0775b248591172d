//! Reward and failures: the engagement cost spread over the episode, and the limits whose
//! violation ends an episode. Adding a cost term touches `crate::metrics` only.
//!
//! # The reward is the cost
//! The reward weights are the weights of the engagement cost ([`CostWeights`], module docs
//! of [`crate::metrics`]). Each step is rewarded with minus the increment of the running cost
//! `J_k` (the cost of the metrics accumulated so far, without the failure charge):
//! `r_k = −(J_k − J_{k−1})`, `J_0 = 0`, and the step that ends a failed episode is charged
//! the failure weight as well. The sum telescopes: the return of an episode is exactly
//! `−J` of its summary (to rounding, ≈ 1e-12 relative) when the `reward` option keeps the
//! defaults, so that an agent optimises what it is judged on. The terms that are only known
//! at their time (the lurch 20 ms after lock-up, the shuffle at the end of the settle window,
//! a new jerk peak) are charged in the step they become known; the RMS jerk's increment is
//! negative in smooth steps (the mean falls), and the slip-time term refunds the hold time
//! when a lock-up is confirmed (the lock started `t_hold` earlier).

use crate::error::Validator;
use crate::metrics::{CostWeights, EngagementMetrics};
use crate::plant::PlantState;
use serde::{Deserialize, Serialize};

/// The reward weights: those of the engagement cost (the defaults are the benchmark's).
pub type RewardWeights = CostWeights;

impl CostWeights {
    /// The reward of a step whose episode has the running metrics `m` at its end, given the
    /// running cost `before` at its start; returns the reward and the new running cost. A
    /// non-finite cost (a diverged plant) is charged as a failure on top of `before`.
    pub(crate) fn step_reward(
        &self,
        before: f64,
        m: &EngagementMetrics,
        end: StepEnd,
    ) -> (f64, f64) {
        let after = self.cost(m, false).total;
        let after = if after.is_finite() { after } else { before };
        let failed = end.failure.is_some() || end.unsuccessful_end;
        let charge = if failed { self.failure } else { 0.0 };
        (-(after - before) - charge, after)
    }
}

/// When the reward charges a cost term that is known only at the end of its window: the
/// shuffle, at the end of the settle window (≈ 0.65 s, 130 agent steps after the lock-up
/// that caused it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Credit {
    /// When it is known. Default (the v0 and v1 ids).
    #[default]
    Known,
    /// As its window fills: the shuffle of the settle window so far is charged step by step,
    /// and the step that ends the episode settles the account with the final metrics, so
    /// that the return is still exactly −J. The shuffle's first swing follows the lock-up
    /// within a few steps, and so does most of its charge.
    Running,
}

/// How an environment step ended, for its terminal reward terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct StepEnd {
    /// A failure.
    pub failure: Option<Failure>,
    /// Truncated at the time limit without a held, settled lock-up.
    pub unsuccessful_end: bool,
}

/// Limits whose violation ends an episode as a failure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FailureLimits {
    /// Engine idle speed \[rad/s\]; below it the engine stalls. Default 80 (≈ 760 rpm).
    pub idle_speed: f64,
    /// Largest admissible chamber pressure \[Pa\]. Default 80e5, the seal rating of the
    /// slave cylinder (R; docs/MODEL.md §6 "Pressure limits"): the water hammer of an admissible
    /// command, the bearing hitting its stop at full current, reaches ≈ 58 bar with the 45 bar
    /// supply (≈ ρ·c·v of the line; the Fig. 6 drive), which must not count as a failure.
    pub max_pressure: f64,
}

impl Default for FailureLimits {
    fn default() -> Self {
        Self {
            idle_speed: 80.0,
            max_pressure: 80e5,
        }
    }
}

impl FailureLimits {
    /// Records every bad limit in `v` (the caller scopes it as `limits`).
    pub(crate) fn check(&self, v: &mut Validator) {
        v.finite("idle_speed", self.idle_speed);
        v.positive("max_pressure", self.max_pressure);
    }

    /// The failure of state `s`, if any (`finite`: whether every state value is finite).
    pub(crate) fn failure(&self, s: &PlantState, finite: bool) -> Option<Failure> {
        if !finite {
            Some(Failure::NonFinite)
        } else if s.omega_e < self.idle_speed {
            Some(Failure::Stall)
        } else if s.p_2 > self.max_pressure {
            Some(Failure::OverPressure)
        } else {
            None
        }
    }
}

/// Why an episode failed. The serde names (`stall`, ...) are the names every front uses;
/// the numbers are the codes of the Python arrays (0 = none).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[repr(u8)]
pub enum Failure {
    /// The engine fell below its idle speed.
    Stall = 1,
    /// The chamber pressure exceeded its limit.
    OverPressure = 2,
    /// The state became non-finite.
    NonFinite = 3,
}

impl Failure {
    /// Every failure, in code order.
    pub const ALL: [Failure; 3] = [Failure::Stall, Failure::OverPressure, Failure::NonFinite];

    /// The serde name (`stall`, `over_pressure`, `non_finite`).
    pub fn name(self) -> String {
        crate::names::serde_name(&self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_rewards_are_the_cost_increments() {
        let w = RewardWeights::default();
        let end = |failure, unsuccessful_end| StepEnd {
            failure,
            unsuccessful_end,
        };
        // 0.1 s of slip: 0.2 of time cost.
        let m = EngagementMetrics {
            duration: 0.1,
            ..Default::default()
        };
        let (r, after) = w.step_reward(0.15, &m, end(None, false));
        assert!(
            (after - 0.2).abs() < 1e-15 && (r + 0.05).abs() < 1e-15,
            "{r} {after}"
        );
        let (r, _) = w.step_reward(0.15, &m, end(Some(Failure::Stall), false));
        assert!((r + 0.05 + 20.0).abs() < 1e-12, "{r}");
        let (r, _) = w.step_reward(0.15, &m, end(None, true));
        assert!((r + 0.05 + 20.0).abs() < 1e-12, "{r}");
        // A non-finite cost keeps the running cost and charges the failure.
        let bad = EngagementMetrics {
            duration: f64::NAN,
            ..Default::default()
        };
        let (r, after) = w.step_reward(0.15, &bad, end(Some(Failure::NonFinite), false));
        assert_eq!((r, after), (-20.0, 0.15));
    }

    #[test]
    fn failure_names_are_the_serde_names() {
        let names: Vec<String> = Failure::ALL.iter().map(|f| f.name()).collect();
        assert_eq!(names, ["stall", "over_pressure", "non_finite"]);
    }
}
