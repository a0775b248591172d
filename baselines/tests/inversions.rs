//! Each inversion of the backstepping chain against the forward model it inverts
//! (docs/MODEL.md §2: control model [17-18], pipeline [8], orifice [7]).

use baselines::control_model::ControlModel;
use env_core::line::LineModel;
use env_core::params::Params;
use env_core::plant::PlantModel;
use nalgebra::{Complex, DMatrix};

fn model() -> ControlModel {
    ControlModel::new(&Params::default())
}

#[test]
fn belleville_branch_follows_the_state() {
    let m = model();
    // 2.0 kN is reached on the rising branch (≈ 3 mm) and, past the peak, on the falling one.
    let force = 2000.0;
    let rising = m.invert_belleville(force, 1e-3).unwrap();
    let falling = m.invert_belleville(force, 8.5e-3).unwrap();
    assert!(rising < 5e-3 && falling > 5e-3, "{rising} {falling}");
    for x in [rising, falling] {
        assert!(
            (m.belleville.eval(x)[0] - force).abs() < 1e-6,
            "forward at {x}"
        );
    }
    // The spline is the mean of the plant's curves at the breakpoints.
    let plant = PlantModel::new(Params::default(), 1e-3).unwrap();
    for &x in &Params::default().actuator.belleville_engage.x {
        assert!((m.belleville.eval(x)[0] - plant.actuator().mean_belleville(x)).abs() < 1e-6);
    }
    // Past the peak there is no solution.
    assert!(m.invert_belleville(5000.0, 5e-3).is_none());
}

#[test]
fn static_plate_inverse_gives_the_load() {
    let m = model();
    let plate = m.plate();
    for n in [0.0, 500.0, 2000.0, 4000.0] {
        let (f_b, _) = m.bearing_force_for_load(n);
        let x_c2 = plate.equilibrium(f_b);
        assert!(
            (plate.clamp_load(x_c2) - n).abs() < 1e-3 * n.max(1.0),
            "n = {n}"
        );
    }
}

#[test]
fn pipeline_inverse_matches_the_line_at_low_frequency() {
    let p = Params::default();
    let line = LineModel::new(&p.fluid, &p.line);
    let m = model();
    let (a, b, c, d) = line.state_space();
    let n = a.nrows();
    // Forward response to the inverse's (q_1, p_1) command for a chamber pressure p_2(t) =
    // P·e^{jωt}: the line must deliver the q_2 the inverse was asked for.
    for &w in &[1e-3, 1.0, 10.0, 50.0] {
        // The neglected inertance drop I·ω·q_1 (I = ρl/(π r_0²)) grows with ω: 0.3 % of p_2
        // at 10 rad/s, still far below the orifice's pressure drop of tens of bar.
        let p_tol = if w <= 1.0 { 1e-3 } else { 2e-2 };
        let s = Complex::new(0.0, w);
        let ac = a.map(|x| Complex::new(x, 0.0));
        let lhs = DMatrix::<Complex<f64>>::identity(n, n) * s - ac;
        let g = c.map(|x| Complex::new(x, 0.0))
            * lhs.lu().solve(&b.map(|x| Complex::new(x, 0.0))).unwrap()
            + d.map(|x| Complex::new(x, 0.0));
        // Ask for q_2 = Q with p_2 = P.
        let (q2, p2) = (Complex::new(1e-5, 0.0), Complex::new(2e6, 0.0));
        let q1 = q2 + s * p2 * m.line_compliance;
        let p1 = p2 + q1 * m.line_resistance;
        // Forward: q_2 = G21·q_1 + G22·p_2, p_1 = G11·q_1 + G12·p_2.
        let q2_fwd = g[(1, 0)] * q1 + g[(1, 1)] * p2;
        let p1_fwd = g[(0, 0)] * q1 + g[(0, 1)] * p2;
        let rel_q = (q2_fwd - q2).norm() / q2.norm().max((s * p2 * m.line_compliance).norm());
        // The inverse neglects the fluid inertance, which the orifice inverse cannot feel:
        // p_1 must be right to a small fraction of the line pressure.
        let rel_p = (p1_fwd - p1).norm() / p2.norm();
        println!("ω = {w:>5}: q_2 error {rel_q:.2e}, p_1 error {rel_p:.2e} of p_2");
        assert!(rel_q < 0.02, "q_2 at ω = {w}: {rel_q}");
        assert!(rel_p < p_tol, "p_1 at ω = {w}: {rel_p}");
    }
}

#[test]
fn orifice_inverse_passes_the_requested_flow() {
    let m = model();
    let v = m.valve();
    let pv = Params::default().valve;
    for &(q, p_1) in &[
        (3e-5, 20e5),
        (1e-6, 40e5),
        (-2e-5, 25e5),
        (-4e-7, 3e5),
        (5e-5, 44.5e5),
    ] {
        let x = m.invert_orifice(q, p_1, 0.0);
        let forward = v.inlet_flow(x, p_1);
        // Either the flow is met, or the port is fully open (the drop cannot carry it).
        let full = (x.abs() - pv.stroke).abs() < 1e-12
            || (v.areas(x).0.max(v.areas(x).1) - pv.port_area_max).abs() < 1e-15;
        assert!(
            (forward - q).abs() < 1e-9 * q.abs().max(1e-9) || full,
            "q = {q}, p_1 = {p_1}: {forward}"
        );
    }
    // Static spool: the returned current holds the spool where asked (spring + flow force).
    for &(x, p_1) in &[(-0.3e-3, 20e5), (0.25e-3, 30e5), (0.0, 10e5)] {
        let i = m.current_for_spool(x, p_1);
        let force = Params::default().solenoid.force_constant * i;
        let residual = force - pv.spring_rate * x - pv.preload - v.flow_force(x, p_1);
        assert!(residual.abs() < 1e-9, "x = {x}: residual {residual}");
    }
}
