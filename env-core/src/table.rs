//! Measured curves stored as tables.
//!
//! Interpolation is piecewise linear between breakpoints and constant beyond the ends
//! (the curves in this model are only evaluated inside their travel, which end stops enforce).
//! Piecewise-linear keeps the measured points exact, never overshoots between them, and
//! allows the non-monotonic Belleville curve without spurious wiggles that a spline would add.

use crate::error::Validator;
use serde::{Deserialize, Serialize};

/// A curve `y(x)` given at strictly increasing breakpoints `x`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Table {
    /// Breakpoints, strictly increasing.
    pub x: Vec<f64>,
    /// Values at the breakpoints.
    pub y: Vec<f64>,
}

impl Table {
    /// A table from breakpoints and values (not validated; see [`Table::validate`]).
    pub fn new(x: Vec<f64>, y: Vec<f64>) -> Self {
        Self { x, y }
    }

    /// Checks: at least two points, equal lengths, finite, strictly increasing `x`.
    pub fn validate(&self, v: &mut Validator, name: &str) {
        if self.x.len() != self.y.len() {
            v.fail(
                name,
                format!("{} x, {} y", self.x.len(), self.y.len()),
                "x and y must have the same length",
            );
            return;
        }
        if self.x.len() < 2 {
            v.fail(name, self.x.len(), "needs at least 2 points");
            return;
        }
        for (i, (&x, &y)) in self.x.iter().zip(&self.y).enumerate() {
            if !x.is_finite() {
                v.fail(&format!("{name}.x[{i}]"), x, "must be finite");
            }
            if !y.is_finite() {
                v.fail(&format!("{name}.y[{i}]"), y, "must be finite");
            }
        }
        for i in 1..self.x.len() {
            if self.x[i] <= self.x[i - 1] {
                v.fail(
                    &format!("{name}.x[{i}]"),
                    self.x[i],
                    format!(
                        "x must be strictly increasing (x[{}] = {})",
                        i - 1,
                        self.x[i - 1]
                    ),
                );
            }
        }
    }

    /// Index `k` of the segment `[x[k], x[k+1]]` that holds `x` (clamped to the first/last).
    #[inline]
    fn segment(&self, x: f64) -> usize {
        // partition_point is a branch-light binary search; tables here hold tens of points.
        let k = self.x.partition_point(|&xi| xi <= x);
        k.clamp(1, self.x.len() - 1) - 1
    }

    /// Linear interpolation at `x`, constant beyond the ends.
    #[inline]
    pub fn eval(&self, x: f64) -> f64 {
        let n = self.x.len();
        if x <= self.x[0] {
            return self.y[0];
        }
        if x >= self.x[n - 1] {
            return self.y[n - 1];
        }
        let k = self.segment(x);
        let t = (x - self.x[k]) / (self.x[k + 1] - self.x[k]);
        self.y[k] + t * (self.y[k + 1] - self.y[k])
    }

    /// Slope `dy/dx` of the segment holding `x` (0 beyond the ends).
    pub fn slope(&self, x: f64) -> f64 {
        let n = self.x.len();
        if x < self.x[0] || x > self.x[n - 1] {
            return 0.0;
        }
        let k = self.segment(x);
        (self.y[k + 1] - self.y[k]) / (self.x[k + 1] - self.x[k])
    }

    /// Multiplies every value by `factor`.
    pub fn scaled(&self, factor: f64) -> Self {
        Self::new(self.x.clone(), self.y.iter().map(|y| y * factor).collect())
    }

    /// First and last breakpoint.
    pub fn domain(&self) -> (f64, f64) {
        (self.x[0], self.x[self.x.len() - 1])
    }
}

/// Two curves on one merged grid, so that one segment search yields both values.
///
/// Linear interpolation of a pair on the union of their breakpoints equals the pair of their
/// own linear interpolations, so merging loses nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct TablePair {
    x: Vec<f64>,
    a: Vec<f64>,
    b: Vec<f64>,
    /// `(x_0, 1/Δx)` when the merged breakpoints are evenly spaced (the default Belleville
    /// grid): the segment is then found by arithmetic instead of a binary search.
    uniform: Option<(f64, f64)>,
}

impl TablePair {
    /// Merges `a` and `b` onto the union of their breakpoints.
    pub fn new(a: &Table, b: &Table) -> Self {
        let mut x: Vec<f64> = a.x.iter().chain(&b.x).copied().collect();
        x.sort_by(f64::total_cmp);
        x.dedup();
        let ya = x.iter().map(|&xi| a.eval(xi)).collect();
        let yb = x.iter().map(|&xi| b.eval(xi)).collect();
        let dx = (x[x.len() - 1] - x[0]) / (x.len() - 1) as f64;
        let even = x
            .iter()
            .enumerate()
            .all(|(k, &xk)| (xk - (x[0] + k as f64 * dx)).abs() <= 1e-9 * dx);
        let uniform = even.then(|| (x[0], 1.0 / dx));
        Self {
            x,
            a: ya,
            b: yb,
            uniform,
        }
    }

    /// Both curves at `x` (constant beyond the ends).
    #[inline]
    pub fn eval(&self, x: f64) -> (f64, f64) {
        let n = self.x.len();
        if x <= self.x[0] {
            return (self.a[0], self.b[0]);
        }
        if x >= self.x[n - 1] {
            return (self.a[n - 1], self.b[n - 1]);
        }
        let k = match self.uniform {
            // Rounding may land on the neighbouring segment at a breakpoint: harmless, the
            // interpolant is continuous there.
            Some((x0, inv_dx)) => (((x - x0) * inv_dx) as usize).min(n - 2),
            None => self.x.partition_point(|&xi| xi <= x).clamp(1, n - 1) - 1,
        };
        let t = (x - self.x[k]) / (self.x[k + 1] - self.x[k]);
        (
            self.a[k] + t * (self.a[k + 1] - self.a[k]),
            self.b[k] + t * (self.b[k + 1] - self.b[k]),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_and_clamps() {
        let t = Table::new(vec![0.0, 1.0, 3.0], vec![0.0, 2.0, 0.0]);
        assert_eq!(t.eval(-1.0), 0.0);
        assert_eq!(t.eval(0.5), 1.0);
        assert_eq!(t.eval(2.0), 1.0);
        assert_eq!(t.eval(5.0), 0.0);
        assert_eq!(t.slope(2.0), -1.0);
    }

    #[test]
    fn pair_matches_own_interpolation() {
        let a = Table::new(vec![0.0, 1.0, 3.0], vec![0.0, 2.0, 0.0]);
        let b = Table::new(vec![0.0, 2.0], vec![1.0, 3.0]);
        let p = TablePair::new(&a, &b);
        for i in 0..=40 {
            let x = -0.5 + i as f64 * 0.1;
            let (ya, yb) = p.eval(x);
            assert!((ya - a.eval(x)).abs() < 1e-12 && (yb - b.eval(x)).abs() < 1e-12);
        }
    }

    #[test]
    fn uniform_grid_matches_binary_search() {
        let x: Vec<f64> = (0..19).map(|i| i as f64 * 0.5e-3).collect();
        let y: Vec<f64> = x.iter().map(|v| (v * 700.0).sin()).collect();
        let t = Table::new(x.clone(), y);
        let p = TablePair::new(&t, &t.scaled(0.5));
        assert!(p.uniform.is_some());
        for i in 0..=900 {
            let v = i as f64 * 1e-5;
            let (a, b) = p.eval(v);
            assert!(
                (a - t.eval(v)).abs() < 1e-12 && (b - 0.5 * t.eval(v)).abs() < 1e-12,
                "{v}"
            );
        }
    }

    #[test]
    fn rejects_unsorted() {
        let mut v = Validator::new();
        Table::new(vec![0.0, 2.0, 1.0], vec![0.0; 3]).validate(&mut v, "t");
        let e = v.finish().unwrap_err().to_string();
        assert!(
            e.contains("t.x[2]") && e.contains("strictly increasing"),
            "{e}"
        );
    }
}
