//! Energy balance of the driveline over an engagement (docs/MODEL.md §2, eqs. 30-31; the dissipated
//! energy metric of §5): engine work = change of kinetic and elastic energy + clutch friction
//! loss + viscous losses + work against the road, to 1 %.

use env_core::params::InitialActuator;
use env_core::{Params, PlantModel, PlantState};

const PERIOD: f64 = 1e-3;

/// Runs `periods` control periods at current `i_c`; returns the initial and final states.
fn run(initial: InitialActuator, i_c: f64, periods: usize) -> (PlantModel, PlantState, PlantState) {
    let mut p = Params::default();
    p.scenario.initial_actuator = initial;
    let m = PlantModel::new(p, PERIOD).unwrap();
    let s0 = m.initial_state();
    let mut s = s0;
    for _ in 0..periods {
        m.step(&mut s, i_c);
    }
    (m, s0, s)
}

/// Relative residual `|W_e − (ΔE + losses)| / max(|W_e|, |ΔE| + losses)`, printed with its terms.
fn residual(label: &str, m: &PlantModel, s0: &PlantState, s1: &PlantState) -> f64 {
    let dl = m.driveline();
    let de = dl.mechanical_energy(&s1.driveline()) - dl.mechanical_energy(&s0.driveline());
    let l = s1.ledger();
    let l0 = s0.ledger();
    let w_e = l.engine_work - l0.engine_work;
    let friction = l.friction_loss - l0.friction_loss;
    let damping = l.damping_loss - l0.damping_loss;
    let road = l.road_work - l0.road_work;
    let losses = friction + damping + road;
    let res = w_e - (de + losses);
    let scale = w_e.abs().max(de.abs() + losses);
    println!(
        "{label}: W_e = {w_e:.2} J, ΔE = {de:.2} J, friction = {friction:.2} J, damping = {damping:.2} J, \
         road = {road:.2} J, residual = {res:.3} J ({:.4} %)",
        100.0 * res.abs() / scale
    );
    res.abs() / scale
}

#[test]
fn engagement_from_closed_balances() {
    // Clamped and slipping at t = 0: lock-up, then the shuffle decays.
    let (m, s0, s1) = run(InitialActuator::Closed, 0.0, 1500);
    assert!(s1.friction_loss > 100.0, "no engagement happened");
    let r = residual("closed, 1.5 s", &m, &s0, &s1);
    assert!(r < 0.01, "energy residual {:.4} % ≥ 1 %", 100.0 * r);
}

#[test]
fn engagement_from_open_balances() {
    // Fully open, current dropped to 0: the bearing returns, the plate clamps, the speeds meet.
    let (m, s0, s1) = run(InitialActuator::Open, 0.0, 1500);
    assert!(s1.friction_loss > 100.0, "no engagement happened");
    let r = residual("open → 0 A, 1.5 s", &m, &s0, &s1);
    assert!(r < 0.01, "energy residual {:.4} % ≥ 1 %", 100.0 * r);
}
