//! Reward and failures: the per-period cost, the terminal terms, and the limits whose
//! violation ends an episode. Adding a reward term touches this file only.

use crate::error::Validator;
use crate::plant::PlantState;
use serde::{Deserialize, Serialize};

/// Weights of the per-step cost (see the module docs of [`crate::env`]).
///
/// The defaults make the episode cost track the evaluation's composite cost
/// `t_eng/0.5 s + E/10 kJ + (j_rms/30 m/s³)²`-ish, and make not engaging at all (a timeout)
/// far costlier than any engagement, so that an agent cannot learn to avoid the jerk and the
/// heat of an engagement by leaving the clutch open.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardWeights {
    /// Per second of slipping \[1/s\]. Default 2.
    pub time: f64,
    /// Per kJ dissipated \[1/kJ\]. Default 0.1.
    pub energy: f64,
    /// Per second of (10 m/s³)² jerk. Default 0.11 (= 1 per second of (30 m/s³)²).
    pub jerk: f64,
    /// Added on a successful engagement. Default 2.
    pub lock_bonus: f64,
    /// Subtracted on a failure (stall, over-pressure, non-finite state). Default 10.
    pub failure_penalty: f64,
    /// Subtracted when the time limit ends an episode without a held lock-up. Default 10.
    pub timeout_penalty: f64,
}

impl Default for RewardWeights {
    fn default() -> Self {
        Self {
            time: 2.0,
            energy: 0.1,
            jerk: 0.11,
            lock_bonus: 2.0,
            failure_penalty: 10.0,
            timeout_penalty: 10.0,
        }
    }
}

/// Jerk normalisation of the reward \[m/s³\].
const JERK_SCALE: f64 = 10.0;
/// Energy normalisation of the reward \[J\].
const ENERGY_SCALE: f64 = 1e3;

impl RewardWeights {
    /// Records every bad weight in `v` (the caller scopes it as `reward`).
    pub(crate) fn check(&self, v: &mut Validator) {
        for (name, x) in [
            ("time", self.time),
            ("energy", self.energy),
            ("jerk", self.jerk),
            ("lock_bonus", self.lock_bonus),
            ("failure_penalty", self.failure_penalty),
            ("timeout_penalty", self.timeout_penalty),
        ] {
            v.finite(name, x);
        }
    }

    /// Adds the cost of one control period to `cost` (accumulated in place, term by term:
    /// the order of the sums is part of the bit-for-bit reproducibility of rewards). A new
    /// term reads what it needs from [`Period`] and is added here.
    pub(crate) fn add_period_cost(&self, cost: &mut f64, p: &Period<'_>) {
        let energy = p.state.friction_loss - p.friction_loss_before;
        *cost +=
            self.jerk * (p.jerk / JERK_SCALE).powi(2) * p.dt + self.energy * energy / ENERGY_SCALE;
        if p.slipping {
            *cost += self.time * p.dt;
        }
    }

    /// The reward of an environment step from the summed cost of its periods and how the
    /// step ended; a non-finite cost (a diverged plant) is charged as a failure.
    pub(crate) fn step_reward(&self, cost: f64, end: StepEnd) -> f64 {
        let mut cost = cost;
        if end.success {
            cost -= self.lock_bonus;
        }
        if end.failure.is_some() {
            cost += self.failure_penalty;
        }
        let reward = if cost.is_finite() {
            -cost
        } else {
            -self.failure_penalty
        };
        if end.timed_out_unlocked {
            reward - self.timeout_penalty
        } else {
            reward
        }
    }
}

/// What the reward sees of one control period.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Period<'a> {
    /// Control period [s].
    pub dt: f64,
    /// The plant at the end of the period.
    pub state: &'a PlantState,
    /// Friction energy at the start of the period [J].
    pub friction_loss_before: f64,
    /// Vehicle jerk of the period [m/s³].
    pub jerk: f64,
    /// Lock-up had not been reached before the period.
    pub slipping: bool,
}

/// How an environment step ended, for its terminal reward terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct StepEnd {
    /// A held, settled lock-up.
    pub success: bool,
    /// A failure.
    pub failure: Option<Failure>,
    /// Truncated at the time limit without any lock-up.
    pub timed_out_unlocked: bool,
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
    fn period_cost_adds_its_terms() {
        let w = RewardWeights::default();
        // 1 ms of slipping at 10 m/s³ dissipating 10 J.
        let state = PlantState {
            friction_loss: 15.0,
            ..Default::default()
        };
        let period = |jerk, slipping| Period {
            dt: 1e-3,
            state: &state,
            friction_loss_before: 5.0,
            jerk,
            slipping,
        };
        let mut c = 0.0;
        w.add_period_cost(&mut c, &period(10.0, true));
        assert!((c - (0.11e-3 + 0.1 * 0.01 + 2e-3)).abs() < 1e-15);
        let mut locked = 0.0;
        w.add_period_cost(&mut locked, &period(0.0, false));
        assert!((locked - 0.1 * 0.01).abs() < 1e-15);
    }

    #[test]
    fn terminal_terms() {
        let w = RewardWeights::default();
        let end = |success, failure, timed_out_unlocked| StepEnd {
            success,
            failure,
            timed_out_unlocked,
        };
        assert_eq!(w.step_reward(0.5, end(true, None, false)), 1.5);
        assert_eq!(
            w.step_reward(0.5, end(false, Some(Failure::Stall), false)),
            -10.5
        );
        assert_eq!(w.step_reward(f64::NAN, end(false, None, false)), -10.0);
        assert_eq!(w.step_reward(0.5, end(false, None, true)), -10.5);
    }

    #[test]
    fn failure_names_are_the_serde_names() {
        let names: Vec<String> = Failure::ALL.iter().map(|f| f.name()).collect();
        assert_eq!(names, ["stall", "over_pressure", "non_finite"]);
    }
}
