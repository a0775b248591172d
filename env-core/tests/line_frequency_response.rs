//! Frequency response of the modal fluid-line model against the exact dissipative line
//! (docs/MODEL.md §2, eq. 8: Yang & Tobler's modal approximation with exact DC gains).
//!
//! `G(jω) = C(jωI − A)⁻¹B + D` of [`LineModel::state_space`] is compared channel by channel
//! with [`LineModel::exact_response`]: the transfer channels `p_1/p_2`, `q_2/q_1` up to 80 % of
//! the 5th mode, the impedance channels `p_1/q_1`, `q_2/p_2` at DC and below 80 % of the 1st.

use env_core::line::LineModel;
use env_core::params::{FluidParams, LineParams};
use nalgebra::{Complex, DMatrix};

type C64 = Complex<f64>;

/// Grid points per band (the requirement asks for at least 2000).
const POINTS: usize = 4000;

fn model() -> LineModel {
    LineModel::new(&FluidParams::default(), &LineParams::default())
}

/// The modal model's 2×2 frequency response at `s`, as `[[p1/q1, p1/p2], [q2/q1, q2/p2]]`.
struct Modal {
    a: DMatrix<C64>,
    b: DMatrix<C64>,
    c: DMatrix<C64>,
    d: DMatrix<C64>,
}

impl Modal {
    fn new(m: &LineModel) -> Self {
        let (a, b, c, d) = m.state_space();
        let cx = |x: DMatrix<f64>| x.map(|v| C64::new(v, 0.0));
        Self {
            a: cx(a),
            b: cx(b),
            c: cx(c),
            d: cx(d),
        }
    }

    fn response(&self, s: C64) -> [[C64; 2]; 2] {
        let n = self.a.nrows();
        let si_a = DMatrix::<C64>::identity(n, n) * s - &self.a;
        let x = si_a
            .lu()
            .solve(&self.b)
            .expect("sI − A is regular off the poles");
        let g = &self.c * x + &self.d;
        [[g[(0, 0)], g[(0, 1)]], [g[(1, 0)], g[(1, 1)]]]
    }
}

/// `ω_k = k/POINTS · ω_max`, `k = 1..=POINTS`: dense, excludes 0, includes the band edge.
fn grid(omega_max: f64) -> impl Iterator<Item = f64> {
    (1..=POINTS).map(move |k| omega_max * k as f64 / POINTS as f64)
}

#[test]
fn transfer_channels_within_2_percent_up_to_80_percent_of_mode_5() {
    let m = model();
    let modal = Modal::new(&m);
    let omega_max = 0.8 * m.omega[4];
    // (worst relative error, frequency) per channel: p1/p2 = (0,1), q2/q1 = (1,0).
    let mut worst = [(0.0f64, 0.0f64); 2];
    for w in grid(omega_max) {
        let s = C64::new(0.0, w);
        let g = modal.response(s);
        let e = m.exact_response(s);
        for (k, &(r, c)) in [(0, 1), (1, 0)].iter().enumerate() {
            let err = (g[r][c] - e[r][c]).norm() / e[r][c].norm();
            if err > worst[k].0 {
                worst[k] = (err, w);
            }
        }
    }
    let names = ["p1/p2", "q2/q1"];
    for (k, name) in names.iter().enumerate() {
        println!(
            "{name}: max relative error {:.3} % at ω = {:.0} rad/s (band 0..{:.0} rad/s = 0.8·ω_5, {POINTS} points)",
            100.0 * worst[k].0,
            worst[k].1,
            omega_max
        );
    }
    for (k, name) in names.iter().enumerate() {
        assert!(
            worst[k].0 < 0.02,
            "{name}: relative error {:.3} % at ω = {:.0} rad/s exceeds 2 %",
            100.0 * worst[k].0,
            worst[k].1
        );
    }
}

#[test]
fn impedance_channels_exact_at_dc() {
    let m = model();
    let (a, b, c, d) = m.state_space();
    // Static gain −C·A⁻¹·B + D of the realisation itself.
    let dc = -&c * a.lu().solve(&b).expect("A is regular (all modes damped)") + d;
    let z11 = dc[(0, 0)];
    let y22 = dc[(1, 1)];
    println!(
        "DC: p1/q1 = {z11:.6e} Pa s/m³ (laminar resistance {:.6e}), q2/p2 = {y22:.3e} m³/(Pa s)",
        m.resistance
    );
    assert!(
        (z11 / m.resistance - 1.0).abs() < 1e-9,
        "p1/q1 at DC = {z11:e}, laminar resistance {:e}",
        m.resistance
    );
    assert!(
        y22.abs() * m.z0 < 1e-9,
        "q2/p2 at DC = {y22:e} (× Z_0 = {:e}) must be 0",
        y22 * m.z0
    );
    // The exact line tends to the same limits: checks both sides agree on what "DC" means.
    let s = C64::new(0.0, 1e-6 * m.omega[0]);
    let e = m.exact_response(s);
    let g = Modal::new(&m).response(s);
    assert!(
        (e[0][0] - m.resistance).norm() / m.resistance < 1e-4,
        "exact p1/q1 near DC = {} vs R = {:e}",
        e[0][0],
        m.resistance
    );
    assert!((g[0][0] - e[0][0]).norm() / m.resistance < 1e-4);
    assert!((g[1][1] - e[1][1]).norm() * m.z0 < 1e-4);
}

#[test]
fn impedance_channels_within_10_percent_of_z0_below_80_percent_of_mode_1() {
    let m = model();
    let modal = Modal::new(&m);
    let omega_max = 0.8 * m.omega[0];
    let z0 = m.z0;
    let (mut worst11, mut worst22) = ((0.0f64, 0.0f64), (0.0f64, 0.0f64));
    // ω < 0.8·ω_1: stop one grid step short of the edge.
    for w in grid(omega_max).take(POINTS - 1) {
        let s = C64::new(0.0, w);
        let g = modal.response(s);
        let e = m.exact_response(s);
        let e11 = (g[0][0] - e[0][0]).norm() / z0;
        let e22 = (g[1][1] - e[1][1]).norm() * z0;
        if e11 > worst11.0 {
            worst11 = (e11, w);
        }
        if e22 > worst22.0 {
            worst22 = (e22, w);
        }
    }
    println!(
        "p1/q1: max |G − G_exact|/Z_0 = {:.3} % at ω = {:.0} rad/s (band 0..{:.0} rad/s = 0.8·ω_1)",
        100.0 * worst11.0,
        worst11.1,
        omega_max
    );
    println!(
        "q2/p2: max |G − G_exact|·Z_0 = {:.3} % at ω = {:.0} rad/s",
        100.0 * worst22.0,
        worst22.1
    );
    assert!(
        worst11.0 < 0.10,
        "p1/q1 error {:.3} % of Z_0 at ω = {:.0} rad/s exceeds 10 %",
        100.0 * worst11.0,
        worst11.1
    );
    assert!(
        worst22.0 < 0.10,
        "q2/p2 error {:.3} % of 1/Z_0 at ω = {:.0} rad/s exceeds 10 %",
        100.0 * worst22.0,
        worst22.1
    );
}
