//! Engagement metrics (docs/MODEL.md §5), accumulated per episode from one sample per control
//! period, so that every front end reports the same numbers.
//!
//! - **lock-up**: `|ω_rel| < ω_lock` held for `t_hold`; engagement time = the first sample
//!   time of the first held lock (episode time, so a multiple of the control period).
//! - **dissipated energy**: `∫|T_c·ω_rel|dt` \[J\] (from the plant's sub-step ledger).
//! - **acceleration and jerk**: `a = r_w·ω̇_w` with `ω̇_w` from the plant's right-hand side,
//!   low-passed by a first-order filter of time constant [`JERK_FILTER_TIME`] (the driveline's
//!   400 Hz main-shaft mode is not felt by passengers), `j = ȧ` by backward difference of the
//!   filtered acceleration; peak `|j|` and RMS `j` over the episode \[m/s³\].
//! - **shuffle**: peak-to-peak of wheel speed about its least-squares linear trend over the
//!   settle window after lock-up, in % of the wheel speed at lock-up.
//! - **lurch**: mean acceleration over [`LURCH_WINDOW`] after lock-up minus the mean over the
//!   same window before it \[m/s²\].
//! - **minimum engine speed** \[rad/s\].
//! - **clamp-load tracking**: RMS of `n_c − n_cd` over the periods with a reference \[N\].
//! - **time above the limiter**: control periods ending with `ω_e` above the rev limiter's
//!   cut speed, times the period \[s\].
//! - **actuator activity**: the coil-current total variation `Σ|i_k − i_{k−1}|` \[A\] over the
//!   commanded (clipped) currents; the non-monotone clamp-load travel `Σ|Δn_c| − (max n_c −
//!   min n_c)` \[N\] (the travel beyond one monotone sweep of the same range: 0 for a load
//!   that only rises, twice the depth of every dip); and the clamp-load reversals, direction
//!   changes of `n_c` larger than [`REVERSAL_BAND`].
//!
//! The metrics and the cost terms are declared once, in the table of [`record`] (the
//! engagement cost `J` is defined there); [`accumulator`] computes the metrics from the
//! samples of an episode, [`schema`] says what a metric and a cost term are.

pub mod accumulator;
pub mod record;
pub mod schema;

pub use accumulator::{
    detrended_peak_to_peak, LockCriteria, MetricsAccumulator, Sample, JERK_FILTER_TIME,
    LURCH_WINDOW, REVERSAL_BAND,
};
pub use record::{
    CostWeights, EngagementCost, EngagementMetrics, COST_TERMS, COST_TERM_COUNT, JERK_BOUND,
    METRICS, METRIC_COUNT,
};
pub use schema::{CostTerm, Metric, MetricKind, MetricValue, Shown};
