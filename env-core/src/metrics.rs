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

use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Time constant of the acceleration filter used for jerk \[s\].
pub const JERK_FILTER_TIME: f64 = 0.01;
/// Averaging window on each side of lock-up for the lurch \[s\].
pub const LURCH_WINDOW: f64 = 0.02;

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
}

/// Metrics of one episode.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EngagementMetrics {
    /// Whether a held lock-up was reached.
    pub locked: bool,
    /// Time of the first held lock-up \[s\], if any.
    pub engagement_time: Option<f64>,
    /// `∫|T_c·ω_rel|dt` \[J\].
    pub dissipated_energy: f64,
    /// Peak `|j|` \[m/s³\].
    pub peak_jerk: f64,
    /// RMS `j` \[m/s³\].
    pub rms_jerk: f64,
    /// Shuffle \[% of the wheel speed at lock-up\], if the settle window was seen.
    pub shuffle: Option<f64>,
    /// Acceleration jump at lock-up \[m/s²\], if locked.
    pub lurch: Option<f64>,
    /// Lowest engine speed \[rad/s\].
    pub min_engine_speed: f64,
    /// RMS `n_c − n_cd` \[N\], if a reference was tracked.
    pub clamp_load_rms_error: Option<f64>,
    /// Episode duration \[s\].
    pub duration: f64,
    /// Time the engine spent above its rev limiter's cut speed \[s\] (whole control periods
    /// that end above it; for every engine model: a held torque that races the engine shows
    /// here). Absent in older summaries: 0.
    #[serde(default)]
    pub time_above_limiter: f64,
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
        }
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
