//! Fluid line between valve and chamber: dissipative modal model (docs/MODEL.md eq. 8,
//! Yang & Tobler 1991), a two-port with inputs `(q_1, p_2)` and outputs `(p_1, q_2)`.
//!
//! Mode `i` (two states `p_i`, `q_i`):
//! `ṗ_i = −(b_i/d)·q_i + a·q_1`, `q̇_i = (b_i/a)·p_i − σ·q_i − d·p_2`, with
//! `c = sqrt(β_e/ρ)`, `σ = 8ν/r_0²`, `a = 2β_e/(π r_0² l)`, `d = 2π r_0²/(ρ l)`,
//! `b_i = (−1)^(i+1)·(2i−1)·π·c²/l²`, `ω_i = (2i−1)·π·c/(2l)`.
//! These poles and residues are exactly those of the Mittag-Leffler expansion of the laminar
//! line `sech Γ`, so truncation is the only error, and it sits in the DC gains: 6 modes keep
//! 96.6 % of the laminar resistance and 94.7 % of the pressure and flow transmission.
//!
//! **DC correction.** docs/MODEL.md proposes rescaling the modal residues. With two inputs and two
//! outputs per mode a residue rescaling cannot make all four DC gains exact at once (the
//! products of input and output scalings are tied), and the best such rescaling leaves 7 %
//! error in the transfer channels at 80 % of the 5th mode. We instead add the truncated tail's
//! static part as a direct feedthrough `D` (static residual correction, also known as modal
//! truncation with residualisation): `p_1 = Σ p_i + D_11·q_1 + D_12·p_2`, `q_2 = Σ q_i +
//! D_21·q_1`. Every DC gain is then exact, the transfer channels stay within 1.8 % up to 80 %
//! of the 5th mode, the impedances within 4.3 % of `Z_0` below 80 % of the 1st (see the
//! frequency-response test). The feedthrough costs nothing here, because the valve solves its
//! inlet flow implicitly against `p_1` anyway.
//!
//! **Discretisation.** The line is linear and time-invariant, so each mode is stepped exactly
//! (zero-order hold on its inputs) with the matrix exponential of the augmented 4×4 system,
//! computed with `nalgebra` once per plant. In the scaled states `(p_i, Z_0·q_i)` each block is
//! `[[0, ∓ω_i], [±ω_i, −σ]]`, well conditioned for the exponential.

use super::fluid::FluidParams;
use crate::declare::{parameters, range};
use crate::numeric::{gather_fields, Gather, Lanes, Real};
use nalgebra::{DMatrix, Matrix5};
use serde::{Deserialize, Serialize};

/// Largest number of modes of the fluid line.
pub const MAX_LINE_MODES: usize = 8;

parameters! {
    /// Fluid line (dissipative modal model, Yang & Tobler 1991).
    pub struct LineParams {
        /// `l` \[m\], line length. Default 1.0 (R).
        length: f64 = 1.0, "R",
            range(0.05, 10.0, "m", "default 1; clutch lines of 0.2-3 m");
        /// `r_0` \[m\], inner radius. Default 2e-3 (R).
        inner_radius: f64 = 2e-3, "R",
            range(2e-4, 2e-2, "m", "default 2e-3");
        /// `j` \[-\], number of modes, 1..=8. Default 6 (docs/MODEL.md).
        modes: usize = 6, "–",
            range(1.0, crate::parts::line::MAX_LINE_MODES as f64, "-", "default 6; the modal line model holds at most 8 modes");
    }
}

/// Modal states of the line \[Pa and m³/s\]; entries past the mode count stay 0.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct LineState<T = f64> {
    /// Modal pressures `p_i` \[Pa\].
    pub p: [T; MAX_LINE_MODES],
    /// Modal flows `q_i` \[m³/s\].
    pub q: [T; MAX_LINE_MODES],
}
gather_fields!(LineState { p, q });

/// The continuous modal model of one line.
#[derive(Debug, Clone, PartialEq)]
pub struct LineModel {
    /// Number of modes `j`.
    pub modes: usize,
    /// `c` \[m/s\], speed of sound.
    pub sound_speed: f64,
    /// `σ = 8ν/r_0²` \[1/s\].
    pub sigma: f64,
    /// `a` \[Pa s/m³ per s\], inlet gain.
    pub a: f64,
    /// `d` \[m³/(Pa s²)\], outlet gain.
    pub d: f64,
    /// `b_i` \[1/s²\].
    pub b: [f64; MAX_LINE_MODES],
    /// `ω_i` \[rad/s\].
    pub omega: [f64; MAX_LINE_MODES],
    /// `Z_0 = ρc/(π r_0²)` \[Pa s/m³\], characteristic impedance.
    pub z0: f64,
    /// `R = 8ρνl/(π r_0⁴)` \[Pa s/m³\], laminar resistance.
    pub resistance: f64,
    /// Static feedthrough `[[D_11, D_12], [D_21, D_22]]` of the truncated tail.
    pub feedthrough: [[f64; 2]; 2],
    /// Line length \[m\].
    pub length: f64,
    /// `ρ` \[kg/m³\].
    pub density: f64,
}

impl LineModel {
    /// Builds the model from fluid and geometry.
    pub fn new(fluid: &FluidParams, line: &LineParams) -> Self {
        let (rho, nu, beta) = (fluid.density, fluid.viscosity(), fluid.line_bulk());
        let (l, r0) = (line.length, line.inner_radius);
        let area = std::f64::consts::PI * r0 * r0;
        let c = (beta / rho).sqrt();
        let sigma = 8.0 * nu / (r0 * r0);
        let a = 2.0 * beta / (area * l);
        let d = 2.0 * area / (rho * l);
        let mut b = [0.0; MAX_LINE_MODES];
        let mut omega = [0.0; MAX_LINE_MODES];
        for i in 0..line.modes {
            let k = (2 * i + 1) as f64;
            let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
            b[i] = sign * k * std::f64::consts::PI * c * c / (l * l);
            omega[i] = k * std::f64::consts::PI * c / (2.0 * l);
        }
        let resistance = 8.0 * rho * nu * l / (std::f64::consts::PI * r0.powi(4));
        let mut m = Self {
            modes: line.modes,
            sound_speed: c,
            sigma,
            a,
            d,
            b,
            omega,
            z0: rho * c / area,
            resistance,
            feedthrough: [[0.0; 2]; 2],
            length: l,
            density: rho,
        };
        // Modal DC gains: p1/q1 = Σ aσ/ω_i², p1/p2 = q2/q1 = Σ b_i/ω_i²; exact: R, 1, 1.
        let (mut r_modal, mut t_modal) = (0.0, 0.0);
        for i in 0..m.modes {
            let w2 = m.omega[i] * m.omega[i];
            r_modal += a * sigma / w2;
            t_modal += m.b[i] / w2;
        }
        m.feedthrough = [[resistance - r_modal, 1.0 - t_modal], [1.0 - t_modal, 0.0]];
        m
    }

    /// Continuous state space `(A, B, C, D)` in physical units; states ordered
    /// `p_1..p_j, q_1..q_j`, inputs `(q_1, p_2)`, outputs `(p_1, q_2)`.
    pub fn state_space(&self) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let j = self.modes;
        let mut a = DMatrix::zeros(2 * j, 2 * j);
        let mut b = DMatrix::zeros(2 * j, 2);
        let mut c = DMatrix::zeros(2, 2 * j);
        for i in 0..j {
            a[(i, j + i)] = -self.b[i] / self.d;
            a[(j + i, i)] = self.b[i] / self.a;
            a[(j + i, j + i)] = -self.sigma;
            b[(i, 0)] = self.a;
            b[(j + i, 1)] = -self.d;
            c[(0, i)] = 1.0;
            c[(1, j + i)] = 1.0;
        }
        let f = self.feedthrough;
        let d = DMatrix::from_row_slice(2, 2, &[f[0][0], f[0][1], f[1][0], f[1][1]]);
        (a, b, c, d)
    }

    /// Exact dissipative line (laminar friction) at complex frequency `s`, as
    /// `[[p1/q1, p1/p2], [q2/q1, q2/p2]]`.
    pub fn exact_response(&self, s: nalgebra::Complex<f64>) -> [[nalgebra::Complex<f64>; 2]; 2] {
        let one = nalgebra::Complex::new(1.0, 0.0);
        let root = (one + self.sigma / s).sqrt();
        let gamma = s * (self.length / self.sound_speed) * root;
        let zc = root * self.z0;
        let (tanh, sech) = (gamma.tanh(), one / gamma.cosh());
        [[zc * tanh, sech], [sech, -tanh / zc]]
    }

    /// Modal states at rest with both ends at pressure `p` \[Pa\] (`q_1 = 0`, `p_2 = p`).
    pub fn equilibrium(&self, p: f64) -> LineState {
        // ṗ_i = 0 ⇒ q_i = 0; q̇_i = 0 ⇒ p_i = (a·d/b_i)·p = p·b_i/ω_i² (as ω_i² = b_i²/(a·d)),
        // so p_1 = p·(Σ b_i/ω_i² + D_12) = p.
        let mut s = LineState::default();
        for i in 0..self.modes {
            s.p[i] = p * self.b[i] / (self.omega[i] * self.omega[i]);
        }
        s
    }

    /// Discretises for sub-step `h` \[s\]: exact for `p_2` held and `q_1` linear over the step.
    pub fn discretise(&self, h: f64) -> LineStep {
        let zeros = [0.0; MAX_LINE_MODES];
        let mut step = LineStep {
            phi: [zeros; 4],
            gamma: [zeros; 4],
            ramp: [zeros; 2],
            hold: [zeros; 2],
            inlet_gain: 0.0,
            feedthrough: self.feedthrough,
            modes: self.modes,
        };
        let z0 = self.z0;
        for i in 0..self.modes {
            // Scaled states (p_i, Z_0 q_i), scaled inputs (Z_0 q_1, p_2): block [[0,-w],[w,-σ]];
            // the fifth state is the slope of Z_0 q_1 over the step (first-order hold).
            let w_pq = -self.b[i] / (self.d * z0);
            let w_qp = z0 * self.b[i] / self.a;
            let mut aug = Matrix5::zeros();
            aug[(0, 1)] = w_pq;
            aug[(0, 2)] = self.a / z0;
            aug[(1, 0)] = w_qp;
            aug[(1, 1)] = -self.sigma;
            aug[(1, 3)] = -self.d * z0;
            aug[(2, 4)] = 1.0 / h;
            let e = (aug * h).exp();
            // Back to physical units: x = S⁻¹ x̃ with S = diag(1, Z_0); inputs u = T⁻¹ ũ.
            let phi = [e[(0, 0)], e[(0, 1)] * z0, e[(1, 0)] / z0, e[(1, 1)]];
            let gam = [e[(0, 2)] * z0, e[(0, 3)], e[(1, 2)], e[(1, 3)] / z0];
            let ramp = [e[(0, 4)] * z0, e[(1, 4)]];
            for k in 0..4 {
                step.phi[k][i] = phi[k];
                step.gamma[k][i] = gam[k];
            }
            step.ramp[0][i] = ramp[0];
            step.ramp[1][i] = ramp[1];
            step.hold[0][i] = gam[0] - ramp[0];
            step.hold[1][i] = gam[2] - ramp[1];
            step.inlet_gain += ramp[0];
        }
        step.inlet_gain += self.feedthrough[0][0];
        step
    }
}

/// The line discretised exactly for one sub-step.
///
/// The coefficients are stored by kind across the modes (`[kind][mode]`), zero beyond the
/// line's mode count. One env (`f64`) steps all `MAX_LINE_MODES` entries, a constant trip
/// count with which the compiler steps several modes per vector instruction; a lane group,
/// whose every operation is already a vector of envs, steps only the used modes (the largest
/// count of its envs), a quarter less work at the default 6 of 8. The unused modes stay
/// exactly zero (zero coefficients, zeroed in each period's start) and the sums add one zero
/// after the used modes, which gives the bits of adding all the unused ones (`x + 0` only
/// turns −0 into +0), so both compute the same.
#[derive(Debug, Clone, PartialEq)]
pub struct LineStep<T = f64> {
    /// `e^{A_i h}` by entry `[pp, pq, qp, qq]`, per mode.
    phi: [[T; MAX_LINE_MODES]; 4],
    /// `∫e^{A_i τ}dτ·B_i` by entry `[p←q_1, p←p_2, q←q_1, q←p_2]`, per mode: held inputs.
    gamma: [[T; MAX_LINE_MODES]; 4],
    /// `∫e^{A_i (h−τ)}·B_i·τ/h dτ` of the `q_1` column `[p←q_1, q←q_1]`, per mode: the share
    /// of the end-of-step `q_1` when it varies linearly over the step.
    ramp: [[T; MAX_LINE_MODES]; 2],
    /// `gamma − ramp` of the `q_1` column: the share of the start-of-step `q_1`.
    hold: [[T; MAX_LINE_MODES]; 2],
    /// `∂p_1(h)/∂q_1(h)` [Pa s/m³]: how the end-of-step inlet pressure responds to the
    /// end-of-step inlet flow.
    inlet_gain: T,
    /// The direct terms `[[p_1←q_1, p_1←p_2], [q_2←q_1, q_2←p_2]]`.
    feedthrough: [[T; 2]; 2],
    /// The number of used modes.
    modes: usize,
}
/// By hand, not `gather_fields!`: the mode count is one number for the group (its envs'
/// largest, see [`LineStep`]), not one per lane.
impl Gather for LineStep {
    type Lanes<const W: usize> = LineStep<Lanes<W>>;
    #[inline(always)]
    fn gather<const W: usize>(each: [&Self; W]) -> LineStep<Lanes<W>> {
        LineStep {
            phi: Gather::gather(each.map(|e| &e.phi)),
            gamma: Gather::gather(each.map(|e| &e.gamma)),
            ramp: Gather::gather(each.map(|e| &e.ramp)),
            hold: Gather::gather(each.map(|e| &e.hold)),
            inlet_gain: Gather::gather(each.map(|e| &e.inlet_gain)),
            feedthrough: Gather::gather(each.map(|e| &e.feedthrough)),
            modes: each.iter().map(|e| e.modes).max().unwrap_or(MAX_LINE_MODES),
        }
    }
    #[inline(always)]
    fn scatter<const W: usize>(lanes: &LineStep<Lanes<W>>, l: usize) -> Self {
        LineStep {
            phi: Gather::scatter(&lanes.phi, l),
            gamma: Gather::scatter(&lanes.gamma, l),
            ramp: Gather::scatter(&lanes.ramp, l),
            hold: Gather::scatter(&lanes.hold, l),
            inlet_gain: Gather::scatter(&lanes.inlet_gain, l),
            feedthrough: Gather::scatter(&lanes.feedthrough, l),
            // The group's count: the lane's coefficients beyond its own are zeros.
            modes: lanes.modes,
        }
    }
}

/// The line's response over one sub-step before the inlet flow is known.
#[derive(Debug, Clone, Copy)]
pub struct LinePrediction<T = f64> {
    /// End-of-step `p_1` \[Pa\] with the end-of-step `q_1 = 0`.
    pub inlet_pressure_free: T,
    /// `∂p_1/∂q_1` \[Pa s/m³\].
    pub inlet_gain: T,
}

impl<T: Real> LineStep<T> {
    /// The first half of a step with the outlet pressure `p_2` held and the inlet flow varying
    /// linearly from `q_1_start` to the unknown end value `q_1`: `s` becomes the free response
    /// (`q_1` falling to 0 over the step), and `p_1 = free + gain·q_1`. [`LineStep::finish`]
    /// completes it once `q_1` is known. (In place: the free states are neither zeroed nor
    /// moved, ≈ 3 % of a lane group's instructions; BENCHMARKS.md.)
    #[inline(always)]
    pub fn predict(&self, s: &mut LineState<T>, p_2: T, q_1_start: T) -> LinePrediction<T> {
        let [f_pp, f_pq, f_qp, f_qq] = &self.phi;
        let (g_p, g_q) = (&self.gamma[1], &self.gamma[3]);
        let [k_p, k_q] = &self.hold;
        let used = self.stepped_modes();
        for i in 0..used {
            let (p, q) = (s.p[i], s.q[i]);
            s.p[i] = f_pp[i] * p + f_pq[i] * q + g_p[i] * p_2 + k_p[i] * q_1_start;
            s.q[i] = f_qp[i] * p + f_qq[i] * q + g_q[i] * p_2 + k_q[i] * q_1_start;
        }
        LinePrediction {
            inlet_pressure_free: sum_in_order(&s.p, used) + self.feedthrough[0][1] * p_2,
            inlet_gain: self.inlet_gain,
        }
    }

    /// Completes the step of [`LineStep::predict`] on the same `s` with the end-of-step inlet
    /// flow `q_1`: new states, returns `(p_1, q_2)`.
    #[inline(always)]
    pub fn finish(&self, pred: &LinePrediction<T>, q_1: T, s: &mut LineState<T>) -> (T, T) {
        let [r_p, r_q] = &self.ramp;
        let used = self.stepped_modes();
        for i in 0..used {
            s.p[i] += r_p[i] * q_1;
            s.q[i] += r_q[i] * q_1;
        }
        let p_1 = pred.inlet_pressure_free + pred.inlet_gain * q_1;
        (p_1, sum_in_order(&s.q, used) + self.feedthrough[1][0] * q_1)
    }

    /// The modes a step computes: all of them for one env, the used ones in lanes.
    #[inline(always)]
    fn stepped_modes(&self) -> usize {
        if T::WIDTH == 1 {
            MAX_LINE_MODES
        } else {
            self.modes
        }
    }

    /// Outputs `(p_1, q_2)` of a state under inputs `(q_1, p_2)`.
    pub fn outputs(&self, s: &LineState<T>, q_1: T, p_2: T) -> (T, T) {
        let f = self.feedthrough;
        let (p, q) = (
            sum_in_order(&s.p, MAX_LINE_MODES),
            sum_in_order(&s.q, MAX_LINE_MODES),
        );
        (
            p + f[0][0] * q_1 + f[0][1] * p_2,
            q + f[1][0] * q_1 + f[1][1] * p_2,
        )
    }
}

/// `x[0] + x[1] + …` from the first mode on (the order of a scalar loop; a vectorised sum
/// would round differently), over the first `used` entries and then one zero for the rest
/// (zeros: the bits of adding them all, as `s + 0 + 0 = s + 0`).
#[inline(always)]
fn sum_in_order<T: Real>(x: &[T; MAX_LINE_MODES], used: usize) -> T {
    let sum = x[..used].iter().fold(T::splat(0.0), |sum, &v| sum + v);
    if used < MAX_LINE_MODES {
        sum + T::splat(0.0)
    } else {
        sum
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dc_gains_are_exact() {
        let m = LineModel::new(&FluidParams::default(), &LineParams::default());
        let (a, b, c, d) = m.state_space();
        let dc = -&c * a.clone().try_inverse().unwrap() * &b + d;
        assert!((dc[(0, 0)] / m.resistance - 1.0).abs() < 1e-9);
        assert!((dc[(0, 1)] - 1.0).abs() < 1e-9);
        assert!((dc[(1, 0)] - 1.0).abs() < 1e-9);
        assert!(dc[(1, 1)].abs() < 1e-20);
    }

    #[test]
    fn discrete_step_matches_full_exponential_and_equilibrium_holds() {
        let m = LineModel::new(&FluidParams::default(), &LineParams::default());
        let h = 1e-5;
        let step = m.discretise(h);
        let (a, b, _, _) = m.state_space();
        let n = a.nrows();
        // Full exponential of the scaled augmented system.
        let j = m.modes;
        let mut s = DMatrix::<f64>::identity(n + 2, n + 2);
        for i in 0..j {
            s[(j + i, j + i)] = m.z0;
        }
        s[(n, n)] = m.z0;
        let mut aug = DMatrix::zeros(n + 2, n + 2);
        aug.view_mut((0, 0), (n, n)).copy_from(&a);
        aug.view_mut((0, n), (n, 2)).copy_from(&b);
        let sinv = s.clone().try_inverse().unwrap();
        let e = &sinv * (&s * aug * h * &sinv).exp() * &s;
        let mut st = LineState::default();
        st.p[0] = 1e5;
        st.q[1] = 1e-5;
        let (q1, p2) = (2e-5, 3e5);
        // A constant q_1 (start = end): the first-order hold is the held input.
        let mut next = st;
        let pred = step.predict(&mut next, p2, q1);
        step.finish(&pred, q1, &mut next);
        let mut x = nalgebra::DVector::zeros(n + 2);
        for i in 0..j {
            x[i] = st.p[i];
            x[j + i] = st.q[i];
        }
        x[n] = q1;
        x[n + 1] = p2;
        let y = e * x;
        for i in 0..j {
            assert!((y[i] - next.p[i]).abs() < 1e-6 * 1e5, "p{i}");
            assert!((y[j + i] - next.q[i]).abs() < 1e-6 * 1e-5, "q{i}");
        }
        // Equilibrium at 30 bar stays put and reads 30 bar at both ends.
        let eq = m.equilibrium(30e5);
        let mut s2 = eq;
        let pred = step.predict(&mut s2, 30e5, 0.0);
        let (p1, q2) = step.finish(&pred, 0.0, &mut s2);
        assert!((p1 - 30e5).abs() < 1e-3 && q2.abs() < 1e-15, "{p1} {q2}");
    }

    #[test]
    fn first_order_hold_is_exact_for_a_linear_inlet_flow() {
        // One step of h with q_1 rising linearly equals two steps of h/2 through the midpoint.
        let m = LineModel::new(&FluidParams::default(), &LineParams::default());
        let (whole, half) = (m.discretise(1e-5), m.discretise(0.5e-5));
        let (q0, q1, p2) = (-1e-5, 3e-5, 2e5);
        let mut a = m.equilibrium(10e5);
        a.p[2] += 2e4;
        let mut b = a;
        let pred = whole.predict(&mut a, p2, q0);
        let pa = whole.finish(&pred, q1, &mut a);
        let mid = 0.5 * (q0 + q1);
        let pred = half.predict(&mut b, p2, q0);
        half.finish(&pred, mid, &mut b);
        let pred = half.predict(&mut b, p2, mid);
        let pb = half.finish(&pred, q1, &mut b);
        for i in 0..m.modes {
            assert!(
                (a.p[i] - b.p[i]).abs() < 1e-9 * 1e6,
                "p{i}: {} vs {}",
                a.p[i],
                b.p[i]
            );
            assert!(
                (a.q[i] - b.q[i]).abs() < 1e-9 * 1e-4,
                "q{i}: {} vs {}",
                a.q[i],
                b.q[i]
            );
        }
        assert!(
            (pa.0 - pb.0).abs() < 1e-3 && (pa.1 - pb.1).abs() < 1e-13,
            "{pa:?} {pb:?}"
        );
    }
}
