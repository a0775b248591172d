//! Estimate of the bearing velocity, which production AMTs do not measure.
//!
//! A critically damped second-order observer on the measured position:
//! `x̂' = v̂ + 2ω_f·(x − x̂)`, `v̂' = ω_f²·(x − x̂)`, stepped once per control period (exact
//! enough for `ω_f·T ≤ 0.3`). Its bandwidth `ω_f` trades noise against lag.

/// Position-velocity observer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocityObserver {
    bandwidth: f64,
    period: f64,
    x: f64,
    v: f64,
}

impl VelocityObserver {
    /// An observer of bandwidth `bandwidth` \[rad/s\] sampled every `period` \[s\].
    pub fn new(bandwidth: f64, period: f64) -> Self {
        Self {
            bandwidth,
            period,
            x: 0.0,
            v: 0.0,
        }
    }

    /// Restarts at rest at position `x`.
    pub fn reset(&mut self, x: f64) {
        self.x = x;
        self.v = 0.0;
    }

    /// The estimates `(x̂ [m], v̂ [m/s])`, for controller snapshots.
    pub fn state(&self) -> (f64, f64) {
        (self.x, self.v)
    }

    /// Sets the estimates `(x̂, v̂)` of [`VelocityObserver::state`].
    pub fn set_state(&mut self, (x, v): (f64, f64)) {
        self.x = x;
        self.v = v;
    }

    /// Feeds a measurement \[m\]; returns the velocity estimate \[m/s\].
    pub fn update(&mut self, x: f64) -> f64 {
        let w = self.bandwidth;
        // Substeps keep the Euler update stable for any ω_f·T.
        let n = ((w * self.period) / 0.2).ceil().max(1.0) as usize;
        let h = self.period / n as f64;
        for _ in 0..n {
            let r = x - self.x;
            self.x += h * (self.v + 2.0 * w * r);
            self.v += h * w * w * r;
        }
        self.v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tracks_a_ramp() {
        let mut o = VelocityObserver::new(200.0, 1e-3);
        o.reset(0.0);
        let mut v = 0.0;
        for k in 1..=200 {
            v = o.update(0.05 * k as f64 * 1e-3);
        }
        assert!((v - 0.05).abs() < 1e-4, "{v}");
    }
}
