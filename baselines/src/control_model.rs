//! The controller's model of the plant (docs/MODEL.md eqs. 17-18 and the inversions of the
//! backstepping chain), built from the *nominal* parameters.
//!
//! - mean Belleville curve `(f_be + f_bc)/2` as a natural cubic spline through the table's
//!   breakpoints (C², so that the reference's derivatives exist), and its inverse with the
//!   branch chosen nearest to the present bearing position; the half width of the hysteresis
//!   band, for compensating it in the direction of the desired motion;
//! - static plate: the bearing force that holds a clamp load `n`, from eqs. 11, 13 at rest;
//! - pipeline inverse: the line's low-frequency two-port `q_1 = q_2 + C_l·ṗ_2`,
//!   `p_1 = p_2 + R·q_1` (exact at DC; `C_l = π r_0² l/β_e`, `R` the laminar resistance);
//! - orifice inverse: the spool position that passes `q_1` at inlet pressure `p_1` (eq. 7);
//! - static spool (eq. 17) with the flow force: the current that holds the spool there.

use env_core::actuator::Actuator;
use env_core::line::LineModel;
use env_core::params::Params;
use env_core::plate::Plate;
use env_core::valve::{regularised_sqrt, Valve};

/// A natural cubic spline through `(x_k, y_k)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Spline {
    x: Vec<f64>,
    y: Vec<f64>,
    /// Second derivatives at the knots.
    m: Vec<f64>,
    /// Monotone pieces `(x_a, x_b, y_a, y_b, k)` covering the knot range, each inside knot
    /// segment `k`, found once so that an inversion only searches the pieces that bracket its
    /// target.
    pieces: Vec<(f64, f64, f64, f64, usize)>,
}

impl Spline {
    /// Fits the natural spline (Thomas algorithm on the tridiagonal system).
    pub fn natural(x: Vec<f64>, y: Vec<f64>) -> Self {
        let n = x.len();
        let mut m = vec![0.0; n];
        if n > 2 {
            let h: Vec<f64> = (0..n - 1).map(|i| x[i + 1] - x[i]).collect();
            let mut diag = vec![0.0; n];
            let mut rhs = vec![0.0; n];
            for i in 1..n - 1 {
                diag[i] = 2.0 * (h[i - 1] + h[i]);
                rhs[i] = 6.0 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1]);
            }
            for i in 2..n - 1 {
                let w = h[i - 1] / diag[i - 1];
                diag[i] -= w * h[i - 1];
                rhs[i] -= w * rhs[i - 1];
            }
            for i in (1..n - 1).rev() {
                m[i] = (rhs[i] - h[i] * m[i + 1]) / diag[i];
            }
        }
        let mut spline = Self {
            x,
            y,
            m,
            pieces: Vec::new(),
        };
        spline.pieces = spline.monotone_pieces();
        spline
    }

    fn segment(&self, x: f64) -> usize {
        let n = self.x.len();
        self.x.partition_point(|&xi| xi <= x).clamp(1, n - 1) - 1
    }

    /// `(y, y', y'')` at `x` (cubic continued beyond the ends).
    pub fn eval(&self, x: f64) -> [f64; 3] {
        self.eval_in(self.segment(x), x)
    }

    /// [`Spline::eval`] where `x` is expected in knot segment `k` (a bisection inside one
    /// piece): the segment search, most of an evaluation's cost, runs only if `x` is not there.
    /// Both give the same bits, since the segment `eval` finds is `k` exactly then.
    fn eval_near(&self, k: usize, x: f64) -> [f64; 3] {
        let last = self.x.len() - 2;
        let inside = (k == 0 || self.x[k] <= x) && (k == last || x < self.x[k + 1]);
        self.eval_in(if inside { k } else { self.segment(x) }, x)
    }

    /// The cubic of knot segment `k` at `x`: `(y, y', y'')`.
    fn eval_in(&self, k: usize, x: f64) -> [f64; 3] {
        let h = self.x[k + 1] - self.x[k];
        let (a, b) = ((self.x[k + 1] - x) / h, (x - self.x[k]) / h);
        let (m0, m1) = (self.m[k], self.m[k + 1]);
        let y = a * self.y[k]
            + b * self.y[k + 1]
            + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0;
        let dy = (self.y[k + 1] - self.y[k]) / h
            + ((1.0 - 3.0 * a * a) * m0 + (3.0 * b * b - 1.0) * m1) * h / 6.0;
        [y, dy, a * m0 + b * m1]
    }

    /// Splits every segment at the zeros of `y'` (probed on a fine grid, refined by bisection).
    fn monotone_pieces(&self) -> Vec<(f64, f64, f64, f64, usize)> {
        const PROBES: usize = 8;
        let mut pieces = Vec::new();
        for k in 0..self.x.len() - 1 {
            let (x0, x1) = (self.x[k], self.x[k + 1]);
            let mut cuts = vec![x0];
            for j in 1..PROBES {
                let (xa, xb) = (
                    x0 + (x1 - x0) * (j - 1) as f64 / PROBES as f64,
                    x0 + (x1 - x0) * j as f64 / PROBES as f64,
                );
                if self.eval(xa)[1] * self.eval(xb)[1] < 0.0 {
                    cuts.push(bisect(|x| self.eval(x)[1], xa, xb, 60));
                }
            }
            cuts.push(x1);
            for w in cuts.windows(2) {
                pieces.push((w[0], w[1], self.eval(w[0])[0], self.eval(w[1])[0], k));
            }
        }
        pieces
    }

    /// Every `x` in the knot range with `y(x) = target`, by bisection on the monotone pieces
    /// that bracket it.
    pub fn solve_all(&self, target: f64) -> Vec<f64> {
        self.roots(target, |k, x| self.eval_near(k, x)[0])
    }

    /// [`Spline::solve_all`] with `y(x)` evaluated by `value(k, x)` inside the piece of knot
    /// segment `k`.
    fn roots(&self, target: f64, value: impl Fn(usize, f64) -> f64) -> Vec<f64> {
        let mut roots = Vec::new();
        let last = self.pieces.len() - 1;
        for (j, &(xa, xb, ya, yb, k)) in self.pieces.iter().enumerate() {
            let (fa, fb) = (ya - target, yb - target);
            if fa == 0.0 {
                roots.push(xa);
            } else if fa * fb < 0.0 || (fb == 0.0 && j == last) {
                // 45 halvings of a ≤ 0.5 mm piece: below 1e-16 m.
                roots.push(bisect(|x| value(k, x) - target, xa, xb, 45));
            }
        }
        roots.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        roots
    }
}

fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64, iterations: usize) -> f64 {
    let flo = f(lo);
    for _ in 0..iterations {
        let mid = 0.5 * (lo + hi);
        if (f(mid) > 0.0) == (flo > 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The controller's plant model.
#[derive(Debug, Clone)]
pub struct ControlModel {
    /// Nominal parameters.
    pub params: Params,
    actuator: Actuator,
    valve: Valve,
    plate: Plate,
    /// Mean Belleville curve `f_b(x_c1)` \[N\].
    pub belleville: Spline,
    /// `C_l` \[m³/Pa\], line compliance.
    pub line_compliance: f64,
    /// `R` \[Pa s/m³\], laminar line resistance.
    pub line_resistance: f64,
}

impl ControlModel {
    /// The model of nominal `params`.
    pub fn new(params: &Params) -> Self {
        let actuator = Actuator::new(&params.actuator, &params.fluid);
        let mut x: Vec<f64> = params
            .actuator
            .belleville_engage
            .x
            .iter()
            .chain(&params.actuator.belleville_disengage.x)
            .copied()
            .collect();
        x.sort_by(f64::total_cmp);
        x.dedup();
        let y = x.iter().map(|&xi| actuator.mean_belleville(xi)).collect();
        let line = LineModel::new(&params.fluid, &params.line);
        let area = std::f64::consts::PI * params.line.inner_radius.powi(2);
        Self {
            actuator,
            valve: Valve::new(&params.valve, &params.fluid),
            plate: Plate::new(&params.plate, params.actuator.lever_ratio),
            belleville: Spline::natural(x, y),
            line_compliance: area * params.line.length / params.fluid.line_bulk_modulus,
            line_resistance: line.resistance,
            params: params.clone(),
        }
    }

    /// The valve model.
    pub fn valve(&self) -> &Valve {
        &self.valve
    }

    /// Half the width of the Belleville hysteresis band `(f_be − f_bc)/2` at `x` \[N\].
    pub fn half_band(&self, x: f64) -> f64 {
        let (e, c) = self.actuator.belleville(x);
        0.5 * (e - c)
    }

    /// The plate model.
    pub fn plate(&self) -> &Plate {
        &self.plate
    }

    /// Bearing position where the mean curve gives `force` \[N\], on the branch nearest to
    /// `hint` \[m\] (docs/MODEL.md: the mean curve is not invertible everywhere). `None` if no branch
    /// reaches `force`.
    pub fn invert_belleville(&self, force: f64, hint: f64) -> Option<f64> {
        self.belleville
            .solve_all(force)
            .into_iter()
            .min_by(|a, b| (a - hint).abs().total_cmp(&(b - hint).abs()))
    }

    /// Bearing force \[N\] that holds clamp load `n` \[N\] at rest, and its derivative `d f/d n`.
    pub fn bearing_force_for_load(&self, n: f64) -> (f64, f64) {
        let p = &self.params.plate;
        let x_c2 = p.kiss_travel - n / p.lining_stiffness;
        let c_r = self.params.actuator.lever_ratio;
        let slope = p.cushion.slope(x_c2);
        (
            (p.cushion.eval(x_c2) - n) / c_r,
            (-slope / p.lining_stiffness - 1.0) / c_r,
        )
    }

    /// Pipeline inverse: `(q_1, p_1)` that deliver `q_2` \[m³/s\] into the chamber at `p_2`
    /// \[Pa\] rising at `dp_2` \[Pa/s\].
    pub fn invert_line(&self, q_2: f64, p_2: f64, dp_2: f64) -> (f64, f64) {
        let q_1 = q_2 + self.line_compliance * dp_2;
        (q_1, p_2 + self.line_resistance * q_1)
    }

    /// Orifice inverse: the spool position \[m\] that passes `q_1` \[m³/s\] at inlet pressure
    /// `p_1` \[Pa\]; the port opens fully when the pressure drop cannot carry the flow.
    /// Flows below `blend` \[m³/s\] cross the dead zone linearly between its edges (a hard
    /// dead-zone inverse would jump across it at every sign change of `q_1`).
    pub fn invert_orifice(&self, q_1: f64, p_1: f64, blend: f64) -> f64 {
        let v = &self.params.valve;
        let centre = 0.5 * (v.fill_overlap + v.dump_overlap);
        if q_1.abs() < blend {
            let edge = if q_1 >= 0.0 {
                v.fill_overlap
            } else {
                v.dump_overlap
            };
            return centre + (edge - centre) * q_1.abs() / blend;
        }
        let (edge, drop, sign) = if q_1 > 0.0 {
            (v.fill_overlap, v.supply_pressure - p_1, 1.0)
        } else {
            (v.dump_overlap, p_1 - v.tank_pressure, -1.0)
        };
        let per_area = self.valve.flow_gain() * regularised_sqrt(drop.max(0.0), v.laminar_pressure);
        let area = if per_area > 0.0 {
            (q_1.abs() / per_area).min(v.port_area_max)
        } else {
            v.port_area_max
        };
        (edge + sign * area / v.area_gradient).clamp(-v.stroke, v.stroke)
    }

    /// Static spool (eq. 17) with the flow force: the current \[A\] that holds the spool at
    /// `x_v` \[m\] with inlet pressure `p_1` \[Pa\].
    pub fn current_for_spool(&self, x_v: f64, p_1: f64) -> f64 {
        let v = &self.params.valve;
        (v.spring_rate * x_v + v.preload + self.valve.flow_force(x_v, p_1))
            / self.params.solenoid.force_constant
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spline_interpolates_and_inverts() {
        let s = Spline::natural(vec![0.0, 1.0, 2.0, 3.0], vec![0.0, 2.0, 1.0, 3.0]);
        assert!((s.eval(1.0)[0] - 2.0).abs() < 1e-12);
        let roots = s.solve_all(1.5);
        assert_eq!(roots.len(), 3, "{roots:?}");
        for r in roots {
            assert!((s.eval(r)[0] - 1.5).abs() < 1e-9);
        }
    }

    /// The inversion's evaluations that skip the segment search give the bits of `eval`: at,
    /// between and beyond the knots, NaN included, for every segment a caller may name; and
    /// `solve_all` on the nominal Belleville spline equals its bisections through `eval`.
    #[test]
    fn evaluation_near_a_segment_is_eval_bit_for_bit() {
        let model = ControlModel::new(&Params::default());
        let uneven = Spline::natural(
            vec![-1.0, 0.0, 0.3, 2.0, 2.5],
            vec![1.0, -2.0, 0.5, 3.0, 0.0],
        );
        let two = Spline::natural(vec![0.0, 1.0], vec![1.0, 3.0]);
        let bits = |v: [f64; 3]| v.map(f64::to_bits);
        for s in [&model.belleville, &uneven, &two] {
            let mut xs = vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -0.0, 0.0];
            for w in s.x.windows(2) {
                xs.extend([w[0], w[1], 0.5 * (w[0] + w[1]), w[0] - 1e-7, w[1] + 1e-7]);
                xs.extend([w[0].next_down(), w[1].next_down(), w[0].next_up()]);
            }
            for k in 0..s.x.len() - 1 {
                for &x in &xs {
                    assert_eq!(bits(s.eval_near(k, x)), bits(s.eval(x)), "k = {k}, x = {x}");
                }
            }
        }
        let s = &model.belleville;
        let (lo, hi) =
            s.y.iter()
                .fold((f64::MAX, f64::MIN), |(a, b), &y| (a.min(y), b.max(y)));
        let bits = |roots: Vec<f64>| roots.into_iter().map(f64::to_bits).collect::<Vec<_>>();
        for i in 0..=200 {
            let target = lo + (hi - lo) * i as f64 / 200.0;
            let through_eval = s.roots(target, |_, x| s.eval(x)[0]);
            assert!(!through_eval.is_empty(), "no root of {target}");
            assert_eq!(bits(s.solve_all(target)), bits(through_eval), "{target}");
        }
    }
}
