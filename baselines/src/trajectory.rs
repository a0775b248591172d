//! Smooth references with analytic derivatives.
//!
//! The engagement reference has two phases (MODEL.md §3): an *approach* that brings the
//! bearing from where it starts back over the Belleville peak to the kiss point along a
//! position reference, then the *clamp-load ramp* `n_cd(t)` from 0 to the full load that the
//! paper's chain (eqs. 19-29) tracks. Both use the septic smoothstep
//! `s(τ) = 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷`, whose first three derivatives vanish at both ends, so
//! the joined reference is C³ and every derivative the backstepping needs is analytic.

use serde::{Deserialize, Serialize};

/// `(s, ṡ, s̈, s⃛)` of the septic smoothstep at `τ` (clamped to [0, 1]), per unit `τ`.
pub fn smoothstep(tau: f64) -> [f64; 4] {
    if tau <= 0.0 {
        return [0.0; 4];
    }
    if tau >= 1.0 {
        return [1.0, 0.0, 0.0, 0.0];
    }
    let t = tau;
    let t2 = t * t;
    let t3 = t2 * t;
    [
        t2 * t2 * (35.0 - 84.0 * t + 70.0 * t2 - 20.0 * t3),
        t3 * (140.0 - 420.0 * t + 420.0 * t2 - 140.0 * t3),
        t2 * (420.0 - 1680.0 * t + 2100.0 * t2 - 840.0 * t3),
        t * (840.0 - 5040.0 * t + 8400.0 * t2 - 4200.0 * t3),
    ]
}

/// A smooth transition from `from` to `to` over `[start, start + duration]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Transition {
    /// Start time [s].
    pub start: f64,
    /// Duration [s] (> 0).
    pub duration: f64,
    /// Initial value.
    pub from: f64,
    /// Final value.
    pub to: f64,
}

impl Transition {
    /// `(y, ẏ, ÿ, y⃛)` at time `t`.
    pub fn eval(&self, t: f64) -> [f64; 4] {
        let s = smoothstep((t - self.start) / self.duration);
        let d = self.to - self.from;
        let k = 1.0 / self.duration;
        [
            self.from + d * s[0],
            d * s[1] * k,
            d * s[2] * k * k,
            d * s[3] * k * k * k,
        ]
    }

    /// End time [s].
    pub fn end(&self) -> f64 {
        self.start + self.duration
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_finite_differences() {
        let tr = Transition {
            start: 0.1,
            duration: 0.3,
            from: 2.0,
            to: -1.0,
        };
        let h = 1e-6;
        for k in 1..40 {
            let t = 0.1 + 0.3 * k as f64 / 40.0;
            let (a, b) = (tr.eval(t - h), tr.eval(t + h));
            let y = tr.eval(t);
            for d in 0..3 {
                let fd = (b[d] - a[d]) / (2.0 * h);
                assert!(
                    (fd - y[d + 1]).abs() < 1e-5 * (1.0 + y[d + 1].abs()),
                    "d{d} at {t}"
                );
            }
        }
        assert_eq!(tr.eval(0.0)[0], 2.0);
        assert_eq!(tr.eval(1.0), [-1.0, 0.0, 0.0, 0.0]);
    }
}
