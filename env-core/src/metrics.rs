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

use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Time constant of the acceleration filter used for jerk \[s\].
pub const JERK_FILTER_TIME: f64 = 0.01;
/// Averaging window on each side of lock-up for the lurch \[s\].
pub const LURCH_WINDOW: f64 = 0.02;
/// Smallest clamp-load swing counted as a reversal \[N\] (R: 1 % of a full clamp load, above
/// the plate's numerical noise, far below a chattering actuator's swings).
pub const REVERSAL_BAND: f64 = 50.0;
/// Comfort bound on the vehicle jerk \[m/s³\] (L: the usual 10 m/s³ of shift-quality
/// specifications).
pub const JERK_BOUND: f64 = 10.0;

/// Lock-up detection settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LockCriteria {
    /// `ω_lock` [rad/s]: slip below this counts as locked. Default 1 (the stick band).
    pub slip_threshold: f64,
    /// `t_hold` \[s\]: how long the lock must hold. Default 0.05.
    pub hold_time: f64,
    /// Settle window after lock-up before the episode ends \[s\]. Default 0.6 (≈ 3 periods of
    /// the ≈ 5 Hz first driveline mode).
    pub settle_time: f64,
}

impl Default for LockCriteria {
    fn default() -> Self {
        Self {
            slip_threshold: 1.0,
            hold_time: 0.05,
            settle_time: 0.6,
        }
    }
}

/// One control-period sample of the signals the metrics need.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sample {
    /// Episode time at the end of the period \[s\].
    pub t: f64,
    /// `ω_e − ω_c2` \[rad/s\].
    pub slip: f64,
    /// `ω_e` \[rad/s\].
    pub omega_e: f64,
    /// `ω_w` \[rad/s\].
    pub omega_w: f64,
    /// Vehicle acceleration `r_w·ω̇_w` \[m/s²\].
    pub accel: f64,
    /// Dissipated clutch energy since the episode start \[J\].
    pub friction_energy: f64,
    /// `n_c` \[N\].
    pub clamp_load: f64,
    /// `n_cd` \[N\], if a controller provides a reference.
    pub clamp_load_ref: Option<f64>,
    /// The engine is above its rev limiter's cut speed (`engine.limiter_cut_speed`).
    pub above_limiter: bool,
    /// Coil current commanded for the period (after clipping to the range) \[A\].
    pub current: f64,
}

/// Accumulates [`EngagementMetrics`] sample by sample (serialisable for environment snapshots).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricsAccumulator {
    criteria: LockCriteria,
    period: f64,
    filter_gain: f64,
    accel_filtered: Option<f64>,
    jerk_peak: f64,
    jerk_sq_sum: f64,
    jerk_count: usize,
    lock_start: Option<f64>,
    lock_time: Option<f64>,
    recent_accel: VecDeque<(f64, f64)>,
    lurch: Option<f64>,
    lurch_before: Option<f64>,
    settle: Vec<(f64, f64)>,
    wheel_at_lock: f64,
    min_engine_speed: f64,
    track_sq_sum: f64,
    track_count: usize,
    friction_energy: f64,
    t: f64,
    #[serde(default)]
    above_limiter_time: f64,
    #[serde(default)]
    activity: Activity,
}

/// Running sums of the actuator activity (O(1) per period).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
struct Activity {
    last_current: Option<f64>,
    current_variation: f64,
    /// Last clamp load, its running min and max, and `Σ|Δn_c|`.
    last_load: Option<f64>,
    load_min: f64,
    load_max: f64,
    load_variation: f64,
    /// Direction of the last counted swing (+1 rising, −1 falling, 0 none yet) and the
    /// extreme reached in it.
    direction: i8,
    extreme: f64,
    reversals: u32,
}

impl Activity {
    fn push(&mut self, current: f64, load: f64) {
        if let Some(i) = self.last_current {
            self.current_variation += (current - i).abs();
        }
        self.last_current = Some(current);
        let Some(last) = self.last_load else {
            self.last_load = Some(load);
            (self.load_min, self.load_max, self.extreme) = (load, load, load);
            return;
        };
        self.load_variation += (load - last).abs();
        self.last_load = Some(load);
        self.load_min = self.load_min.min(load);
        self.load_max = self.load_max.max(load);
        // A swing counts once it leaves the extreme of the previous one by the band.
        match self.direction {
            1 if load > self.extreme => self.extreme = load,
            -1 if load < self.extreme => self.extreme = load,
            d => {
                let swing = load - self.extreme;
                if swing.abs() > REVERSAL_BAND {
                    let new = if swing > 0.0 { 1 } else { -1 };
                    if d != 0 && new != d {
                        self.reversals += 1;
                    }
                    self.direction = new;
                    self.extreme = load;
                }
            }
        }
    }

    fn clamp_load_travel(&self) -> f64 {
        (self.load_variation - (self.load_max - self.load_min)).max(0.0)
    }
}

impl MetricsAccumulator {
    /// A fresh accumulator for samples every `period` \[s\].
    pub fn new(criteria: LockCriteria, period: f64) -> Self {
        Self {
            criteria,
            period,
            filter_gain: 1.0 - (-period / JERK_FILTER_TIME).exp(),
            accel_filtered: None,
            jerk_peak: 0.0,
            jerk_sq_sum: 0.0,
            jerk_count: 0,
            lock_start: None,
            lock_time: None,
            recent_accel: VecDeque::new(),
            lurch: None,
            lurch_before: None,
            settle: Vec::new(),
            wheel_at_lock: 0.0,
            min_engine_speed: f64::INFINITY,
            track_sq_sum: 0.0,
            track_count: 0,
            friction_energy: 0.0,
            t: 0.0,
            above_limiter_time: 0.0,
            activity: Activity::default(),
        }
    }

    /// Checks a restored accumulator as a new one of `criteria` sampled every `period` \[s\]
    /// would be after at most `max_periods` samples: the same criteria and period (a period of
    /// 0 would make every step a failure), its filter gain derived from that period, every
    /// number finite (the minimum engine speed may still be +∞ before the first sample), times
    /// and counts within the episode. The error names the field (`metrics.<name>`).
    pub fn check(
        &self,
        criteria: &LockCriteria,
        period: f64,
        max_periods: f64,
    ) -> crate::Result<()> {
        let bad = |name: &str, reason: String| {
            Err(crate::Error::input(format!("metrics.{name}"), reason))
        };
        if self.period != period {
            return bad(
                "period",
                format!("{} s, the control period is {period} s", self.period),
            );
        }
        if self.criteria != *criteria {
            return bad(
                "criteria",
                format!(
                    "{:?}, the env's lock criteria are {criteria:?}",
                    self.criteria
                ),
            );
        }
        let gain = Self::new(*criteria, period).filter_gain;
        if self.filter_gain != gain {
            return bad(
                "filter_gain",
                format!("{}, a period of {period} s gives {gain}", self.filter_gain),
            );
        }
        let a = &self.activity;
        let numbers = [
            ("accel_filtered", self.accel_filtered.unwrap_or(0.0)),
            ("jerk_peak", self.jerk_peak),
            ("jerk_sq_sum", self.jerk_sq_sum),
            ("lock_start", self.lock_start.unwrap_or(0.0)),
            ("lock_time", self.lock_time.unwrap_or(0.0)),
            ("lurch", self.lurch.unwrap_or(0.0)),
            ("lurch_before", self.lurch_before.unwrap_or(0.0)),
            ("wheel_at_lock", self.wheel_at_lock),
            ("track_sq_sum", self.track_sq_sum),
            ("friction_energy", self.friction_energy),
            ("t", self.t),
            ("above_limiter_time", self.above_limiter_time),
            ("activity.last_current", a.last_current.unwrap_or(0.0)),
            ("activity.current_variation", a.current_variation),
            ("activity.last_load", a.last_load.unwrap_or(0.0)),
            ("activity.load_min", a.load_min),
            ("activity.load_max", a.load_max),
            ("activity.load_variation", a.load_variation),
            ("activity.extreme", a.extreme),
        ];
        let pairs = self
            .recent_accel
            .iter()
            .chain(&self.settle)
            .flat_map(|&(x, y)| [x, y]);
        if let Some((name, x)) = numbers.into_iter().find(|(_, x)| !x.is_finite()) {
            return bad(name, format!("{x} is not finite"));
        }
        if self.min_engine_speed.is_nan() || self.min_engine_speed == f64::NEG_INFINITY {
            return bad(
                "min_engine_speed",
                format!("{} is not a speed", self.min_engine_speed),
            );
        }
        if pairs.clone().any(|x| !x.is_finite()) {
            return bad("recent_accel", "holds a non-finite sample".into());
        }
        let duration = max_periods * period;
        for (name, t) in [
            ("t", self.t),
            ("above_limiter_time", self.above_limiter_time),
            ("lock_start", self.lock_start.unwrap_or(0.0)),
            ("lock_time", self.lock_time.unwrap_or(0.0)),
        ] {
            if !(0.0..=duration).contains(&t) {
                return bad(
                    name,
                    format!("{t} s, outside the episode's [0, {duration}] s"),
                );
            }
        }
        for (name, count) in [
            ("jerk_count", self.jerk_count),
            ("track_count", self.track_count),
            ("recent_accel", self.recent_accel.len()),
            ("settle", self.settle.len()),
            ("activity.reversals", a.reversals as usize),
        ] {
            if count as f64 > max_periods {
                return bad(
                    name,
                    format!("{count} samples, an episode has at most {max_periods}"),
                );
            }
        }
        if !(-1..=1).contains(&a.direction) {
            return bad(
                "activity.direction",
                format!("{}: must be -1, 0 or 1", a.direction),
            );
        }
        Ok(())
    }

    /// Records the episode's initial condition (engine speed, acceleration) before any step.
    pub fn start(&mut self, omega_e: f64, accel: f64) {
        self.min_engine_speed = omega_e;
        self.accel_filtered = Some(accel);
    }

    /// Time of the held lock-up, once confirmed.
    pub fn lock_time(&self) -> Option<f64> {
        self.lock_time
    }

    /// Whether the settle window after lock-up has been seen completely.
    pub fn settled(&self) -> bool {
        self.lock_time.is_some_and(|tl| {
            self.t >= tl + self.criteria.hold_time + self.criteria.settle_time - 1e-9
        })
    }

    /// Adds one sample; returns the vehicle jerk of this period \[m/s³\].
    pub fn push(&mut self, s: &Sample) -> f64 {
        self.t = s.t;
        self.friction_energy = s.friction_energy;
        self.min_engine_speed = self.min_engine_speed.min(s.omega_e);
        if s.above_limiter {
            self.above_limiter_time += self.period;
        }
        self.activity.push(s.current, s.clamp_load);
        let prev = self.accel_filtered.unwrap_or(s.accel);
        let a = prev + self.filter_gain * (s.accel - prev);
        self.accel_filtered = Some(a);
        let jerk = (a - prev) / self.period;
        self.jerk_peak = self.jerk_peak.max(jerk.abs());
        self.jerk_sq_sum += jerk * jerk;
        self.jerk_count += 1;
        if let Some(r) = s.clamp_load_ref {
            let e = s.clamp_load - r;
            self.track_sq_sum += e * e;
            self.track_count += 1;
        }
        self.update_lock(s);
        jerk
    }

    fn update_lock(&mut self, s: &Sample) {
        let c = self.criteria;
        let window = LURCH_WINDOW + c.hold_time + 2.0 * self.period;
        self.recent_accel.push_back((s.t, s.accel));
        while self
            .recent_accel
            .front()
            .is_some_and(|&(t, _)| t < s.t - window)
        {
            self.recent_accel.pop_front();
        }
        if let Some(tl) = self.lock_time {
            if s.t <= tl + c.hold_time + c.settle_time + 1e-9 {
                self.settle.push((s.t, s.omega_w));
            }
            if self.lurch.is_none() && s.t >= tl + LURCH_WINDOW - 1e-9 {
                let after = mean_in(&self.recent_accel, tl, tl + LURCH_WINDOW);
                self.lurch = self.lurch_before.zip(after).map(|(b, a)| a - b);
            }
            return;
        }
        if s.slip.abs() < c.slip_threshold {
            // The lock starts at the first sample that sees it.
            let start = *self.lock_start.get_or_insert(s.t);
            if s.t - start >= c.hold_time - 1e-9 {
                self.lock_time = Some(start);
                self.wheel_at_lock = s.omega_w;
                self.lurch_before = mean_in(&self.recent_accel, start - LURCH_WINDOW, start);
                if s.t >= start + LURCH_WINDOW - 1e-9 {
                    let after = mean_in(&self.recent_accel, start, start + LURCH_WINDOW);
                    self.lurch = self.lurch_before.zip(after).map(|(b, a)| a - b);
                }
                self.settle.push((s.t, s.omega_w));
            }
        } else {
            self.lock_start = None;
        }
    }

    /// The metrics so far.
    pub fn finish(&self) -> EngagementMetrics {
        let shuffle = if self.settled() && self.settle.len() >= 3 && self.wheel_at_lock.abs() > 0.0
        {
            Some(100.0 * detrended_peak_to_peak(&self.settle) / self.wheel_at_lock.abs())
        } else {
            None
        };
        EngagementMetrics {
            locked: self.lock_time.is_some(),
            engagement_time: self.lock_time,
            dissipated_energy: self.friction_energy,
            peak_jerk: self.jerk_peak,
            rms_jerk: if self.jerk_count > 0 {
                (self.jerk_sq_sum / self.jerk_count as f64).sqrt()
            } else {
                0.0
            },
            shuffle,
            lurch: self.lurch,
            min_engine_speed: self.min_engine_speed,
            clamp_load_rms_error: (self.track_count > 0)
                .then(|| (self.track_sq_sum / self.track_count as f64).sqrt()),
            duration: self.t,
            time_above_limiter: self.above_limiter_time,
            current_variation: self.activity.current_variation,
            clamp_load_travel: self.activity.clamp_load_travel(),
            clamp_load_reversals: self.activity.reversals,
        }
    }
}

/// What a metric is, for its summary column: the Rust type of its [`EngagementMetrics`] field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MetricKind {
    /// A yes/no outcome (`bool`; a boolean summary column).
    Flag,
    /// A number every episode has (`f64`).
    Value,
    /// A number some episodes lack (`Option<f64>`; NaN in the summary columns, an absent key
    /// in the Python infos).
    Optional,
    /// A count (`u32`; a float summary column).
    Count,
}

impl MetricKind {
    /// The kind's name, as the Python front reads it (`flag`, `value`, `optional`, `count`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Flag => "flag",
            Self::Value => "value",
            Self::Optional => "optional",
            Self::Count => "count",
        }
    }
}

/// The field types of [`EngagementMetrics`] and how each reads as a number.
pub trait MetricValue: Copy {
    /// The kind of a field of this type.
    const KIND: MetricKind;
    /// The value as a number (`None`: the episode has none).
    fn number(self) -> Option<f64>;
}

impl MetricValue for bool {
    const KIND: MetricKind = MetricKind::Flag;
    fn number(self) -> Option<f64> {
        Some(f64::from(u8::from(self)))
    }
}

impl MetricValue for f64 {
    const KIND: MetricKind = MetricKind::Value;
    fn number(self) -> Option<f64> {
        Some(self)
    }
}

impl MetricValue for Option<f64> {
    const KIND: MetricKind = MetricKind::Optional;
    fn number(self) -> Option<f64> {
        self
    }
}

impl MetricValue for u32 {
    const KIND: MetricKind = MetricKind::Count;
    fn number(self) -> Option<f64> {
        Some(f64::from(self))
    }
}

/// How the evaluation report (`clutch-sim compare`) shows a metric.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shown {
    /// Not a row of the report.
    Hidden,
    /// In its SI unit.
    Si,
    /// Divided by `scale`, in `unit` (e.g. `kJ`, 1000).
    In(&'static str, f64),
}

/// One metric of the episode record: a field of [`EngagementMetrics`] and a summary column.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metric {
    /// Field and summary-column name.
    pub name: &'static str,
    /// SI unit (empty for a flag or a count).
    pub unit: &'static str,
    /// What it is, in words (the report's row label before its unit).
    pub label: &'static str,
    /// Its type.
    pub kind: MetricKind,
    /// Its row of the evaluation report.
    pub shown: Shown,
}

impl Metric {
    /// The report's unit and divisor (`None`: not in the report).
    pub fn report_unit(&self) -> Option<(&'static str, f64)> {
        match self.shown {
            Shown::Hidden => None,
            Shown::Si => Some((self.unit, 1.0)),
            Shown::In(unit, scale) => Some((unit, scale)),
        }
    }
}

/// One term of the engagement cost: a weight of [`CostWeights`] and a field of
/// [`EngagementCost`] (summary column `cost_<name>`). The term is `weight · measure / scale`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostTerm {
    /// Weight, term and column (`cost_<name>`) name.
    pub name: &'static str,
    /// Unit of the scale (empty: the measure is dimensionless).
    pub unit: &'static str,
    /// The measure's scale.
    pub scale: f64,
    /// Default weight (the benchmark's cost).
    pub weight: f64,
    /// The term as the docs write it, after `<name>·` (e.g. `t_slip / 0.5 s`).
    pub formula: &'static str,
    /// What it charges, in words.
    pub label: &'static str,
}

/// `a + b + c + …` of the named fields of `$c`, in the order given (left to right).
macro_rules! sum_fields {
    ($c:ident; $first:ident $(, $rest:ident)*) => { $c.$first $(+ $c.$rest)* };
}

/// The episode record: the metrics (name, type, SI unit, label, report row) and the cost
/// terms (name, default weight, scale with its unit, docs formula, label, measure). From it
/// derive [`EngagementMetrics`], [`CostWeights`], [`EngagementCost`], [`METRICS`],
/// [`COST_TERMS`] (the summary columns of every front and the docs text) and the cost.
macro_rules! episode_record {
    (
        metrics {
            $( $(#[$mattr:meta])* $m:ident: $mty:ty, $munit:literal, $mlabel:literal, $shown:expr; )*
        }
        costs {
            $( $(#[$cattr:meta])* $c:ident = $w:literal, per $scale:expr, $cunit:literal,
               $formula:literal, $clabel:literal, |$mp:pat_param, $fp:pat_param| $measure:expr; )*
        }
    ) => {
        /// Metrics of one episode (rows of [`METRICS`], in its order).
        #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
        pub struct EngagementMetrics {
            $( $(#[$mattr])* pub $m: $mty, )*
        }

        /// The metrics of the episode record, in field and summary-column order.
        pub const METRICS: &[Metric] = &[
            $( Metric {
                name: stringify!($m),
                unit: $munit,
                label: $mlabel,
                kind: <$mty as MetricValue>::KIND,
                shown: $shown,
            }, )*
        ];
        /// Number of metrics.
        pub const METRIC_COUNT: usize = [$(stringify!($m)),*].len();

        impl EngagementMetrics {
            /// Every metric as a number, in [`METRICS`] order (`None`: the episode has none; a
            /// flag is 0 or 1).
            pub fn numbers(&self) -> [Option<f64>; METRIC_COUNT] {
                [$( MetricValue::number(self.$m), )*]
            }
        }

        /// Weights of the engagement cost `J` (module docs); the defaults are the benchmark's
        /// cost, the one every summary reports. All are dimensionless (the scales are those of
        /// [`COST_TERMS`]).
        #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
        #[serde(default, deny_unknown_fields)]
        pub struct CostWeights {
            $( $(#[$cattr])* pub $c: f64, )*
        }

        impl Default for CostWeights {
            fn default() -> Self {
                Self { $( $c: $w, )* }
            }
        }

        /// The engagement cost of an episode, term by term (each already weighted).
        #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
        pub struct EngagementCost {
            /// The sum of the terms.
            pub total: f64,
            $( #[doc = concat!("Weighted ", $clabel, ".")] pub $c: f64, )*
        }

        /// The terms of the engagement cost, in field and summary-column order.
        pub const COST_TERMS: &[CostTerm] = &[
            $( CostTerm {
                name: stringify!($c),
                unit: $cunit,
                scale: $scale,
                weight: $w,
                formula: $formula,
                label: $clabel,
            }, )*
        ];
        /// Number of cost terms.
        pub const COST_TERM_COUNT: usize = [$(stringify!($c)),*].len();

        impl EngagementCost {
            /// The weighted terms in [`COST_TERMS`] order (without the total).
            pub fn terms(&self) -> [f64; COST_TERM_COUNT] {
                [$( self.$c, )*]
            }
        }

        impl CostWeights {
            /// The weights with their field names.
            pub fn named(&self) -> [(&'static str, f64); COST_TERM_COUNT] {
                [$( (stringify!($c), self.$c), )*]
            }

            /// The cost of an episode with metrics `m`; `failed` adds the failure charge. Also
            /// the running cost of an episode in progress (`failed = false`, `m` from
            /// [`MetricsAccumulator::finish`]): its increments are the default reward.
            pub fn cost(&self, m: &EngagementMetrics, failed: bool) -> EngagementCost {
                let mut c = EngagementCost {
                    total: 0.0,
                    $( $c: {
                        let ($mp, $fp): (&EngagementMetrics, bool) = (m, failed);
                        self.$c * $measure / $scale
                    }, )*
                };
                // Summed in a fixed order (part of the bit-for-bit reproducibility of rewards).
                c.total = sum_fields!(c; $($c),*);
                c
            }
        }
    };
}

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
        /// Direction changes of the clamp load by more than [`REVERSAL_BAND`]. Absent in older
        /// summaries: 0.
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

/// Mean of the samples with `lo ≤ t < hi`.
fn mean_in(samples: &VecDeque<(f64, f64)>, lo: f64, hi: f64) -> Option<f64> {
    let (sum, n) = samples
        .iter()
        .filter(|&&(t, _)| t >= lo - 1e-9 && t < hi - 1e-9)
        .fold((0.0, 0usize), |(s, n), &(_, a)| (s + a, n + 1));
    (n > 0).then(|| sum / n as f64)
}

/// Peak-to-peak of `y` about its least-squares line in `t`.
pub fn detrended_peak_to_peak(samples: &[(f64, f64)]) -> f64 {
    let n = samples.len() as f64;
    let (st, sy) = samples
        .iter()
        .fold((0.0, 0.0), |(a, b), &(t, y)| (a + t, b + y));
    let (mt, my) = (st / n, sy / n);
    let (sty, stt) = samples.iter().fold((0.0, 0.0), |(a, b), &(t, y)| {
        (a + (t - mt) * (y - my), b + (t - mt) * (t - mt))
    });
    let slope = if stt > 0.0 { sty / stt } else { 0.0 };
    let (lo, hi) = samples
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &(t, y)| {
            let r = y - my - slope * (t - mt);
            (lo.min(r), hi.max(r))
        });
    hi - lo
}
