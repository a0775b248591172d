//! Smooth references with analytic derivatives.
//!
//! The engagement reference has two phases (docs/MODEL.md §3): an *approach* that brings the
//! bearing from where it starts back over the Belleville peak to the kiss point along a
//! position reference, then the *clamp-load ramp* `n_cd(t)` from 0 to the full load that the
//! paper's chain (eqs. 19-29) tracks. Both use the septic smoothstep
//! `s(τ) = 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷`, whose first three derivatives vanish at both ends, so
//! the joined reference is C³ and every derivative the backstepping needs is analytic.

use serde::{Deserialize, Serialize};

/// Shape of a smooth transition.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Shape {
    /// `3τ² − 2τ³`: C¹.
    Cubic,
    /// `10τ³ − 15τ⁴ + 6τ⁵`: C².
    Quintic,
    /// `35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷`: C³.
    #[default]
    Septic,
}

impl Shape {
    /// Polynomial coefficients of `s(τ)`, lowest power first.
    fn coefficients(self) -> &'static [f64] {
        match self {
            Shape::Cubic => &[0.0, 0.0, 3.0, -2.0],
            Shape::Quintic => &[0.0, 0.0, 0.0, 10.0, -15.0, 6.0],
            Shape::Septic => &[0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0],
        }
    }
}

/// `(s, ṡ, s̈, s⃛)` of the smoothstep `shape` at `τ` (clamped to \[0, 1\]), per unit `τ`.
pub fn smoothstep(shape: Shape, tau: f64) -> [f64; 4] {
    if tau <= 0.0 {
        return [0.0; 4];
    }
    if tau >= 1.0 {
        return [1.0, 0.0, 0.0, 0.0];
    }
    let c = shape.coefficients();
    let mut out = [0.0; 4];
    for (d, o) in out.iter_mut().enumerate() {
        // d-th derivative of Σ c_k τ^k, by Horner on the falling-factorial coefficients.
        let mut acc = 0.0;
        for k in (d..c.len()).rev() {
            let falling: f64 = (0..d).map(|j| (k - j) as f64).product();
            acc = acc * tau + c[k] * falling;
        }
        *o = acc;
    }
    out
}

/// A smooth transition from `from` to `to` over `[start, start + duration]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Transition {
    /// Start time \[s\].
    pub start: f64,
    /// Duration \[s\] (> 0).
    pub duration: f64,
    /// Initial value.
    pub from: f64,
    /// Final value.
    pub to: f64,
    /// Shape.
    pub shape: Shape,
}

impl Transition {
    /// `(y, ẏ, ÿ, y⃛)` at time `t`.
    pub fn eval(&self, t: f64) -> [f64; 4] {
        let s = smoothstep(self.shape, (t - self.start) / self.duration);
        let d = self.to - self.from;
        let k = 1.0 / self.duration;
        [
            self.from + d * s[0],
            d * s[1] * k,
            d * s[2] * k * k,
            d * s[3] * k * k * k,
        ]
    }

    /// End time \[s\].
    pub fn end(&self) -> f64 {
        self.start + self.duration
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_finite_differences() {
        for shape in [Shape::Cubic, Shape::Quintic, Shape::Septic] {
            let tr = Transition {
                start: 0.1,
                duration: 0.3,
                from: 2.0,
                to: -1.0,
                shape,
            };
            let h = 1e-6;
            for k in 1..40 {
                let t = 0.1 + 0.3 * k as f64 / 40.0;
                let (a, b) = (tr.eval(t - h), tr.eval(t + h));
                let y = tr.eval(t);
                for d in 0..3 {
                    let fd = (b[d] - a[d]) / (2.0 * h);
                    let tol = 1e-5 * (1.0 + y[d + 1].abs());
                    assert!((fd - y[d + 1]).abs() < tol, "{shape:?} d{d} at {t}");
                }
            }
            assert_eq!(tr.eval(0.0)[0], 2.0);
            assert_eq!(tr.eval(1.0), [-1.0, 0.0, 0.0, 0.0]);
            // Continuous at the end: s → 1 and ṡ → 0 from inside.
            let end = smoothstep(shape, 1.0 - 1e-9);
            assert!(
                (end[0] - 1.0).abs() < 1e-6 && end[1].abs() < 1e-6,
                "{shape:?} {end:?}"
            );
        }
    }
}
