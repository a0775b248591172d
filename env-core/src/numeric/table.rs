//! Measured curves stored as tables.
//!
//! Interpolation is piecewise linear between breakpoints and constant beyond the ends
//! (the curves in this model are only evaluated inside their travel, which end stops enforce).
//! Piecewise-linear keeps the measured points exact, never overshoots between them, and
//! allows the non-monotonic Belleville curve without spurious wiggles that a spline would add.

use super::number::{Lanes, Number, SameBits};
use crate::error::Validator;
use serde::{Deserialize, Serialize};

/// Most breakpoints a table may hold: measured curves have tens (the bound keeps a plant's
/// size, and its copies per env, bounded).
pub const MAX_TABLE_POINTS: usize = 1 << 16;

/// A curve `y(x)` given at 2 to [`MAX_TABLE_POINTS`] strictly increasing breakpoints `x`.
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

    /// Checks: 2 to [`MAX_TABLE_POINTS`] points, equal lengths, finite, strictly increasing `x`.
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
        if self.x.len() > MAX_TABLE_POINTS {
            v.fail(
                name,
                self.x.len(),
                format!("at most {MAX_TABLE_POINTS} points"),
            );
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

    /// [`Table::eval`] of `W` envs at once (the lanes of a group that shares this table): the
    /// same operations per lane, the interpolation in lanes.
    #[inline(always)]
    pub(crate) fn eval_lanes<const W: usize>(&self, x: Lanes<W>) -> Lanes<W> {
        if let Some(ends) = self.one_segment() {
            // The default cushion spring: every lane's search would find the one segment.
            return one_segment_lanes(ends.map(Lanes::splat), x);
        }
        let k = segments(&self.x, x);
        let t = fraction(&self.x, &k, x);
        let (y0, y1) = gather(&self.y, &k);
        ends(&self.x, x, (&self.y, y0 + t * (y1 - y0)))
    }

    /// `[x_0, x_1, y_0, y_1]` of a table of one segment (two breakpoints).
    #[inline(always)]
    pub(crate) fn one_segment(&self) -> Option<[f64; 4]> {
        match (&self.x[..], &self.y[..]) {
            (&[x0, x1], &[y0, y1]) => Some([x0, x1, y0, y1]),
            _ => None,
        }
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
    /// Segment `k`'s ends `[x_k, x_{k+1}, a_k, a_{k+1}, b_k, b_{k+1}]`, the values of `x`, `a`
    /// and `b` again: a lane's look-up loads one segment (one bounds check, one or two cache
    /// lines) instead of six entries of three vectors.
    segments: Vec<[f64; 6]>,
}

impl TablePair {
    /// Merges `a` and `b` onto the union of their breakpoints.
    pub fn new(a: &Table, b: &Table) -> Self {
        let mut x: Vec<f64> = a.x.iter().chain(&b.x).copied().collect();
        x.sort_by(f64::total_cmp);
        x.dedup();
        let ya: Vec<f64> = x.iter().map(|&xi| a.eval(xi)).collect();
        let yb: Vec<f64> = x.iter().map(|&xi| b.eval(xi)).collect();
        let dx = (x[x.len() - 1] - x[0]) / (x.len() - 1) as f64;
        let even = x
            .iter()
            .enumerate()
            .all(|(k, &xk)| (xk - (x[0] + k as f64 * dx)).abs() <= 1e-9 * dx);
        // The lanes' segment index goes through `i32` (see `segment_lanes`).
        let uniform = (even && x.len() - 2 <= i32::MAX as usize).then(|| (x[0], 1.0 / dx));
        let segments = (0..x.len() - 1)
            .map(|k| [x[k], x[k + 1], ya[k], ya[k + 1], yb[k], yb[k + 1]])
            .collect();
        Self {
            x,
            a: ya,
            b: yb,
            uniform,
            segments,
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

    /// [`TablePair::eval`] of `W` envs at once (the lanes of a group that shares this pair),
    /// which loads the lanes' segments only where one differs from those of `kept` (the last
    /// look-up's), and keeps them: a bearing crosses a segment of the Belleville grid in tens
    /// of sub-steps. The same values, so the same bits.
    #[inline(always)]
    pub(crate) fn eval_lanes_kept<const W: usize>(
        &self,
        x: Lanes<W>,
        kept: &mut KeptSegments<W>,
    ) -> (Lanes<W>, Lanes<W>) {
        let k = self.segment_lanes(x);
        if k != kept.segments {
            *kept = KeptSegments {
                segments: k,
                values: gather_segments(&self.segments, &k),
            };
        }
        let [x0, x1, a0, a1, b0, b1] = kept.values;
        let t = (x - x0) / (x1 - x0);
        (
            ends(&self.x, x, (&self.a, a0 + t * (a1 - a0))),
            ends(&self.x, x, (&self.b, b0 + t * (b1 - b0))),
        )
    }

    /// Each lane's segment (as [`TablePair::eval`] finds it).
    #[inline(always)]
    fn segment_lanes<const W: usize>(&self, x: Lanes<W>) -> [usize; W] {
        let n = self.x.len();
        match self.uniform {
            Some((x0, inv_dx)) => {
                // `(((x − x_0)/Δx) as usize).min(n − 2)` of the scalar look-up: clamped in
                // lanes first (NaN and below to 0), so that the conversion is a plain one.
                let at = (x - Lanes::splat(x0)) * Lanes::splat(inv_dx);
                let at = Number::min(
                    Number::max(at, Lanes::splat(0.0)),
                    Lanes::splat((n - 2) as f64),
                );
                // Through `i32` without `as`'s saturation and NaN test, which AVX2 converts
                // four at a time (it has no packed conversion to `i64`).
                let mut k = [0; W];
                for (k, &at) in k.iter_mut().zip(&at.0) {
                    // SAFETY: `at` lies in `[0, n − 2]` (clamped above, NaN to 0) and
                    // `n − 2 ≤ i32::MAX` wherever `uniform` is set (`TablePair::new`).
                    *k = unsafe { at.to_int_unchecked::<i32>() } as usize;
                }
                k
            }
            None => segments(&self.x, x),
        }
    }
}

/// The segments that a look-up in lanes found and their values
/// `[x_k, x_{k+1}, a_k, a_{k+1}, b_k, b_{k+1}]` (`TablePair::eval_lanes_kept`), for the
/// look-ups in one pair only (a period's Belleville band); by default none (no look-up matches
/// it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeptSegments<const W: usize> {
    segments: [usize; W],
    values: [Lanes<W>; 6],
}

impl<const W: usize> Default for KeptSegments<W> {
    fn default() -> Self {
        Self {
            segments: [usize::MAX; W],
            values: [Lanes([f64::NAN; W]); 6],
        }
    }
}

/// The same values bit for bit.
fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(a, b)| a.to_bits() == b.to_bits())
}

impl SameBits for Table {
    fn same_bits(&self, other: &Self) -> bool {
        same_bits(&self.x, &other.x) && same_bits(&self.y, &other.y)
    }
}

impl SameBits for TablePair {
    fn same_bits(&self, other: &Self) -> bool {
        // The grid's spacing follows from the grid.
        same_bits(&self.x, &other.x) && same_bits(&self.a, &other.a) && same_bits(&self.b, &other.b)
    }
}

/// Tables up to this many breakpoints find a lane's segment by counting the breakpoints at or
/// below `x` (compares in lanes) rather than by a binary search per lane.
const COUNTED_SEARCH_MAX: usize = 32;

/// [`Table::segment`] of each lane: `#{x_i ≤ x}` (what `partition_point` finds in a strictly
/// increasing grid; 0 for NaN), clamped to the first/last segment.
#[inline(always)]
fn segments<const W: usize>(grid: &[f64], x: Lanes<W>) -> [usize; W] {
    let n = grid.len();
    let mut k = [0; W];
    if n <= COUNTED_SEARCH_MAX {
        for &xi in grid {
            for (k, &x) in k.iter_mut().zip(&x.0) {
                *k += usize::from(xi <= x);
            }
        }
    } else {
        for (k, &x) in k.iter_mut().zip(&x.0) {
            *k = grid.partition_point(|&xi| xi <= x);
        }
    }
    for k in &mut k {
        *k = (*k).clamp(1, n - 1) - 1;
    }
    k
}

/// `(v[k_l], v[k_l + 1])` in lane `l`, for segments `k_l` (plain loops: `array::from_fn`
/// over indices is not inlined).
#[inline(always)]
fn gather<const W: usize>(v: &[f64], k: &[usize; W]) -> (Lanes<W>, Lanes<W>) {
    let (mut lo, mut hi) = ([0.0; W], [0.0; W]);
    for (l, &k) in k.iter().enumerate() {
        (lo[l], hi[l]) = (v[k], v[k + 1]);
    }
    (Lanes(lo), Lanes(hi))
}

/// The `M` values of segment `k_l` in lane `l` (`M` lane vectors).
#[inline(always)]
fn gather_segments<const W: usize, const M: usize>(
    segments: &[[f64; M]],
    k: &[usize; W],
) -> [Lanes<W>; M] {
    let mut out = [Lanes([0.0; W]); M];
    for (l, &k) in k.iter().enumerate() {
        let segment = &segments[k];
        for (v, &s) in out.iter_mut().zip(segment) {
            v.0[l] = s;
        }
    }
    out
}

/// `(x − x_k)/(x_{k+1} − x_k)` per lane, for segments `k`.
#[inline(always)]
fn fraction<const W: usize>(grid: &[f64], k: &[usize; W], x: Lanes<W>) -> Lanes<W> {
    let (x0, x1) = gather(grid, k);
    (x - x0) / (x1 - x0)
}

/// [`Table::eval`] of one-segment tables `[x_0, x_1, y_0, y_1]` (each lane its own) in lanes:
/// the same operations in the same order, the end tests as selects.
#[inline(always)]
pub(crate) fn one_segment_lanes<const W: usize>(
    [x0, x1, y0, y1]: [Lanes<W>; 4],
    x: Lanes<W>,
) -> Lanes<W> {
    let t = (x - x0) / (x1 - x0);
    let inside = y0 + t * (y1 - y0);
    Lanes::select(x.le(x0), y0, Lanes::select(x.ge(x1), y1, inside))
}

/// The first value at or below the first breakpoint, the last at or above the last, else
/// `inside` (the order of the scalar look-up's tests).
#[inline(always)]
fn ends<const W: usize>(grid: &[f64], x: Lanes<W>, (y, inside): (&[f64], Lanes<W>)) -> Lanes<W> {
    let n = grid.len();
    let below = x.le(Lanes::splat(grid[0]));
    let above = x.ge(Lanes::splat(grid[n - 1]));
    Lanes::select(
        below,
        Lanes::splat(y[0]),
        Lanes::select(above, Lanes::splat(y[n - 1]), inside),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numeric::number::PerLane;
    use crate::numeric::real::Real;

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

    /// The look-up of a lane group that shares a table gives each lane the bits of the one-env
    /// look-up: ends, breakpoints, between them, NaN, signed zeros, infinities; uniform and
    /// uneven grids, short (counted) and long (binary search) ones.
    #[test]
    fn lanes_look_up_what_one_env_looks_up() {
        let uneven = Table::new(
            vec![-1e-3, 0.0, 0.4e-3, 2e-3, 2.1e-3],
            vec![5.0, -0.0, 3.0, 7.5, 1.0],
        );
        let uniform: Vec<f64> = (0..19).map(|i| i as f64 * 0.5e-3).collect();
        let uniform = Table::new(
            uniform.clone(),
            uniform.iter().map(|v| (v * 900.0).cos()).collect(),
        );
        let long: Vec<f64> = (0..50).map(|i| (i as f64).powf(1.3) * 1e-4).collect();
        let long = Table::new(long.clone(), long.iter().map(|v| v * v).collect());
        let mut xs = vec![
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.0,
            -0.0,
            1.0,
            -1.0,
        ];
        for t in [&uneven, &uniform, &long] {
            xs.extend(&t.x);
            xs.extend(t.x.iter().map(|x| x + 1e-19));
            xs.extend(t.x.windows(2).map(|w| 0.3 * w[0] + 0.7 * w[1]));
        }
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
        // Each x in lanes alone, and the look-ups in sequence with their segments kept from
        // one to the next (nearby points share segments: `xs` runs along each grid).
        let (mut kept, mut reused) = (KeptSegments::default(), 0);
        for t in [&uneven, &uniform, &long] {
            let pair = TablePair::new(t, &t.scaled(0.85));
            for x in xs.chunks(4).filter(|c| c.len() == 4) {
                let lanes = Lanes::<4>::from_fn(|l| x[l]);
                let one = t.eval_lanes(lanes);
                let (a, b) = pair.eval_lanes_kept(lanes, &mut KeptSegments::default());
                let before = kept.segments;
                let (ka, kb) = pair.eval_lanes_kept(lanes, &mut kept);
                reused += usize::from(kept.segments == before);
                for (l, &x) in x.iter().enumerate() {
                    assert!(same(one.0[l], t.eval(x)), "table at {x}");
                    let (ea, eb) = pair.eval(x);
                    assert!(same(a.0[l], ea) && same(b.0[l], eb), "pair at {x}");
                    assert!(same(ka.0[l], ea) && same(kb.0[l], eb), "kept pair at {x}");
                }
            }
            // Kept segments belong to one pair: the next starts from none.
            kept = KeptSegments::default();
        }
        assert!(reused > 0, "no look-up reused its segments");
        // Tables that differ in a zero's sign only are not shared: each lane keeps its bits.
        let minus = Table::new(vec![0.0, 1.0], vec![-0.0, 1.0]);
        let plus = Table::new(vec![0.0, 1.0], vec![0.0, 1.0]);
        let tables = PerLane::new([minus.clone(), plus.clone(), minus, plus]);
        let y = <Lanes<4> as Real>::lookup(&tables, Lanes::splat(-1.0));
        let bits = (-0.0f64).to_bits();
        assert_eq!(y.0.map(f64::to_bits), [bits, 0, bits, 0]);
    }

    #[test]
    fn rejects_too_many_points() {
        let n = MAX_TABLE_POINTS + 1;
        let mut v = Validator::new();
        Table::new((0..n).map(|i| i as f64).collect(), vec![0.0; n]).validate(&mut v, "t");
        let e = v.finish().unwrap_err().to_string();
        assert!(
            e.contains("t") && e.contains("65537") && e.contains("at most 65536"),
            "{e}"
        );
        let mut v = Validator::new();
        let n = MAX_TABLE_POINTS;
        Table::new((0..n).map(|i| i as f64).collect(), vec![0.0; n]).validate(&mut v, "t");
        assert!(v.finish().is_ok());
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
