//! The episode record declared once: one table of the metrics (name, type, SI unit, label,
//! report row) and of the cost terms (name, default weight, scale with its unit, docs formula,
//! label, measure), from which [`EngagementMetrics`], [`CostWeights`], [`EngagementCost`],
//! [`METRICS`], [`COST_TERMS`] and the cost derive (macro `episode_record!` of
//! [`super::schema`]).
//!
//! # The engagement cost
//! [`CostWeights::cost`] turns the metrics of an episode into the one engagement cost `J`
//! that every tool reports (the episode summary's `cost`, `clutch-sim`, Python `evaluate`)
//! and that the default reward spreads over the episode (`env::reward`). All terms are
//! dimensionless, ≈ 1 for the paper's backstepping baseline on the nominal upshift:
//!
//! ```text
//! J = w_t·t_slip/0.5 s + w_rms·(j_rms/10 m/s³ − 1)⁺ + w_pk·(j_peak/10 m/s³ − 1)⁺
//!   + w_l·|lurch|/1 m/s² + w_s·shuffle/2 % + w_i·TV(i_c)/1 A + w_n·travel(n_c)/10 kN
//!   + w_lim·t_limiter/0.1 s + w_f·[failed]
//! ```
//!
//! - `t_slip` is the slip time: the engagement time if the clutch locked, else the whole
//!   episode. Time and heat are **not both** charged: they correlate at 0.92 over the
//!   baselines' episodes, and time is the one defined the same way on every task (the heat
//!   of a launch is ten times an upshift's), the one a shift-quality engineer specifies, and
//!   the one that accrues every period an episode has not locked (so the reward spread from
//!   it charges an open clutch from the first step, not only at the time limit). The
//!   dissipated energy is still reported.
//! - Comfort is scored against the 10 m/s³ jerk bound ([`JERK_BOUND`]): only the excess
//!   counts, for both the peak and the RMS jerk.
//! - A failed episode (stall, over-pressure, non-finite state, or no held, settled lock-up
//!   within the time limit) is charged `w_f` **plus** every term it accrued (nothing is
//!   dropped; its slip time is the whole episode).

use super::schema::{episode_record, CostTerm, Metric, MetricValue, Shown};
use serde::{Deserialize, Serialize};

/// Comfort bound on the vehicle jerk \[m/s³\] (L: the usual 10 m/s³ of shift-quality
/// specifications).
pub const JERK_BOUND: f64 = 10.0;

/// `(x / JERK_BOUND − 1)⁺`: the jerk above the comfort bound, in bounds.
fn over_bound(jerk: f64) -> f64 {
    (jerk / JERK_BOUND - 1.0).max(0.0)
}

episode_record! {
    metrics {
        /// Whether a held lock-up was reached.
        locked: bool, "", "locked", Shown::Hidden;
        /// Time of the first held lock-up \[s\], if any.
        engagement_time: Option<f64>, "s", "engagement time", Shown::Si;
        /// `∫|T_c·ω_rel|dt` \[J\].
        dissipated_energy: f64, "J", "dissipated energy", Shown::In("kJ", 1e3);
        /// Peak `|j|` \[m/s³\].
        peak_jerk: f64, "m/s³", "peak jerk", Shown::Si;
        /// RMS `j` \[m/s³\].
        rms_jerk: f64, "m/s³", "RMS jerk", Shown::Si;
        /// Shuffle \[% of the wheel speed at lock-up\], if the settle window was seen.
        shuffle: Option<f64>, "%", "shuffle", Shown::Si;
        /// Acceleration jump at lock-up \[m/s²\], if locked.
        lurch: Option<f64>, "m/s²", "lurch", Shown::Si;
        /// Lowest engine speed \[rad/s\].
        min_engine_speed: f64, "rad/s", "min engine speed", Shown::Si;
        /// RMS `n_c − n_cd` \[N\], if a reference was tracked.
        clamp_load_rms_error: Option<f64>, "N", "clamp-load RMS error", Shown::Si;
        /// Time the engine spent above its rev limiter's cut speed \[s\] (whole control
        /// periods that end above it; for every engine model: a held torque that races the
        /// engine shows here). Absent in older summaries: 0.
        #[serde(default)]
        time_above_limiter: f64, "s", "time above the limiter", Shown::Hidden;
        /// Episode duration \[s\].
        duration: f64, "s", "duration", Shown::Hidden;
        /// Coil-current total variation `Σ|i_k − i_{k−1}|` \[A\]. Absent in older summaries: 0.
        #[serde(default)]
        current_variation: f64, "A", "coil-current variation", Shown::Si;
        /// Non-monotone clamp-load travel `Σ|Δn_c| − (max − min)` \[N\]. Absent in older
        /// summaries: 0.
        #[serde(default)]
        clamp_load_travel: f64, "N", "non-monotone clamp-load travel", Shown::In("kN", 1e3);
        /// Direction changes of the clamp load by more than
        /// [`REVERSAL_BAND`](super::accumulator::REVERSAL_BAND). Absent in older summaries: 0.
        #[serde(default)]
        clamp_load_reversals: u32, "", "clamp-load reversals", Shown::Si;
    }
    costs {
        /// Per 0.5 s of slip time. Default 1.
        time = 1.0, per 0.5, "s", "t_slip / 0.5 s",
            "``t_slip`` the slip time (the whole episode if it never locks)",
            |m, _| m.engagement_time.unwrap_or(m.duration);
        /// Per 10 m/s³ of RMS jerk above the bound. Default 0.5.
        rms_jerk = 0.5, per 1.0, "", "(j_rms / 10 m/s³ − 1)⁺",
            "RMS jerk above the 10 m/s³ comfort bound",
            |m, _| over_bound(m.rms_jerk);
        /// Per 10 m/s³ of peak jerk above the bound. Default 0.1.
        peak_jerk = 0.1, per 1.0, "", "(j_peak / 10 m/s³ − 1)⁺", "peak jerk above the bound",
            |m, _| over_bound(m.peak_jerk);
        /// Per 1 m/s² of lurch (either sign). Default 1.
        lurch = 1.0, per 1.0, "m/s²", "|lurch| / 1 m/s²", "the acceleration jump at lock-up",
            |m, _| m.lurch.map_or(0.0, f64::abs);
        /// Per 2 % of shuffle. Default 1.
        shuffle = 1.0, per 2.0, "%", "shuffle / 2 %", "the wheel-speed oscillation after lock-up",
            |m, _| m.shuffle.unwrap_or(0.0);
        /// Per 1 A of coil-current total variation. Default 0.1.
        current_variation = 0.1, per 1.0, "A", "Σ|Δi_c| / 1 A", "the coil-current total variation",
            |m, _| m.current_variation;
        /// Per 10 kN of non-monotone clamp-load travel. Default 1.
        clamp_load_travel = 1.0, per 1e4, "N", "travel(n_c) / 10 kN",
            "the non-monotone clamp-load travel ``Σ|Δn_c| − (max − min)``",
            |m, _| m.clamp_load_travel;
        /// Per 0.1 s above the rev limiter. Default 1.
        limiter = 1.0, per 0.1, "s", "t_limiter / 0.1 s", "time above the rev limiter",
            |m, _| m.time_above_limiter;
        /// Charged once for a failed episode (on top of its accrued terms). Default 20, above
        /// the cost of any engagement of the baselines, so that failing never pays.
        failure = 20.0, per 1.0, "", "[failed]",
            "a stall, over-pressure, non-finite state or no settled lock-up",
            |_, failed| if failed { 1.0 } else { 0.0 };
    }
}

impl CostWeights {
    /// Records every bad weight in `v`.
    pub fn check(&self, v: &mut crate::error::Validator) {
        for (name, x) in self.named() {
            if v.finite(name, x) {
                v.non_negative(name, x);
            }
        }
    }
}
