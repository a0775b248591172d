//! The metrics of an episode (definitions in the module docs of [`super`]), accumulated from
//! one sample per control period.

use super::record::EngagementMetrics;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Time constant of the acceleration filter used for jerk \[s\].
pub const JERK_FILTER_TIME: f64 = 0.01;
/// Averaging window on each side of lock-up for the lurch \[s\].
pub const LURCH_WINDOW: f64 = 0.02;
/// Smallest clamp-load swing counted as a reversal \[N\] (R: 1 % of a full clamp load, above
/// the plate's numerical noise, far below a chattering actuator's swings).
pub const REVERSAL_BAND: f64 = 50.0;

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
    pub fn check(&self, criteria: &LockCriteria, period: f64, max_periods: f64) -> Result<()> {
        let bad = |name: &str, reason: String| Err(Error::input(format!("metrics.{name}"), reason));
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
        self.metrics(self.settled())
    }

    /// The metrics so far, with the shuffle of the settle window so far (before the window
    /// has ended: a running estimate, which the end of the window replaces).
    pub fn running(&self) -> EngagementMetrics {
        self.metrics(self.lock_time.is_some())
    }

    /// The metrics so far, with the shuffle if `with_shuffle` (and three samples of the
    /// window exist).
    fn metrics(&self, with_shuffle: bool) -> EngagementMetrics {
        let shuffle = if with_shuffle && self.settle.len() >= 3 && self.wheel_at_lock.abs() > 0.0 {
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
