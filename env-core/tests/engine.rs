//! The map engine (docs/MODEL.md §6) with the clutch held open: rev limiter, idle governor and the
//! torque response's two time constants, each measured on the plant.

use env_core::params::{EngineModel, InitialActuator, Params};
use env_core::{PlantModel, PlantState};

const T: f64 = 1e-3;

/// A map engine at `omega_e` with the clutch held open (full current) and no intervention.
fn open_clutch(omega_e: f64, demand: f64) -> (PlantModel, PlantState) {
    let mut p = Params::default();
    p.engine.model = EngineModel::Map;
    p.tcu.intervention = false;
    p.scenario.demand = demand;
    p.scenario.engine_speed = omega_e;
    p.scenario.slip_speed = omega_e - 100.0;
    p.scenario.initial_actuator = InitialActuator::Open;
    let m = PlantModel::new(p, T).unwrap();
    let s = m.initial_state();
    (m, s)
}

fn run(m: &PlantModel, s: &mut PlantState, seconds: f64, request: Option<f64>) -> Vec<PlantState> {
    let i_max = m.params().solenoid.current_max;
    (0..(seconds / T).round() as usize)
        .map(|_| {
            m.step_with(s, i_max, request);
            assert_eq!(s.n_c, 0.0, "the clutch stays open");
            *s
        })
        .collect()
}

#[test]
fn limiter_holds_the_speed_in_its_band_under_full_demand() {
    let (m, mut s) = open_clutch(500.0, 1.0);
    let e = m.params().engine.clone();
    let states = run(&m, &mut s, 3.0, None);
    let first = states
        .iter()
        .position(|s| s.omega_e > e.limiter_restore_speed)
        .expect("full demand brings the engine to the limiter");
    let band = &states[first..];
    let (lo, hi) = band.iter().fold((f64::INFINITY, 0f64), |(lo, hi), s| {
        (lo.min(s.omega_e), hi.max(s.omega_e))
    });
    println!(
        "limiter: ω_e in [{lo:.2}, {hi:.2}] rad/s over {:.2} s",
        band.len() as f64 * T
    );
    // The ECU samples the speed once per period: the band is overshot by at most one
    // period's speed change (T_max/J_e·T ≈ 0.7 rad/s).
    assert!(lo >= e.limiter_restore_speed - 1.0, "{lo}");
    assert!(hi <= e.limiter_cut_speed + 1.0, "{hi}");
    assert!(band.iter().any(|s| s.fuel_cut == 1.0) && band.iter().any(|s| s.fuel_cut == 0.0));
}

#[test]
fn idle_governor_holds_idle_with_no_demand() {
    for start in [84.0, 95.0, 75.0] {
        let (m, mut s) = open_clutch(start, 0.0);
        let states = run(&m, &mut s, 4.0, None);
        let idle = m.params().engine.idle_speed;
        let settled = &states[1000..];
        let (lo, hi) = settled.iter().fold((f64::INFINITY, 0f64), |(lo, hi), s| {
            (lo.min(s.omega_e), hi.max(s.omega_e))
        });
        println!("idle from {start}: ω_e in [{lo:.2}, {hi:.2}] after 1 s");
        assert!(
            lo >= 0.95 * idle && hi <= 1.05 * idle,
            "from {start}: [{lo}, {hi}]"
        );
        let last = states.last().unwrap();
        assert!(
            (last.omega_e - idle).abs() < 0.01 * idle,
            "{}",
            last.omega_e
        );
    }
}

/// Time for the delivered torque to cover 63.2 % of a step of the request.
fn time_constant(from: f64, to: f64) -> f64 {
    let (mut m, mut s) = open_clutch(300.0, 0.5);
    // A heavy flywheel keeps the speed (and so T_max and T_f) constant during the step.
    let mut p = m.params().clone();
    p.driveline.engine_inertia = 1e3;
    m = PlantModel::new(p, T).unwrap();
    s.t_air = from;
    s.t_e = from;
    let states = run(&m, &mut s, 1.0, Some(to));
    let target = from + (1.0 - (-1f64).exp()) * (to - from);
    let k = states
        .iter()
        .position(|s| (s.t_e - target) * (to - from).signum() >= 0.0)
        .expect("the torque reaches 63 % of the step");
    // Interpolate between the periods around the crossing.
    let (a, b) = (if k > 0 { states[k - 1].t_e } else { from }, states[k].t_e);
    (k as f64 + (target - a) / (b - a)) * T
}

#[test]
fn torque_response_time_constants_from_steps() {
    let e = Params::default().engine;
    let up = time_constant(20.0, 120.0);
    let down = time_constant(120.0, 20.0);
    println!(
        "torque response: τ_up = {:.1} ms, τ_down = {:.1} ms",
        1e3 * up,
        1e3 * down
    );
    assert!((up / e.rise_time_constant - 1.0).abs() < 0.02, "{up}");
    assert!((down / e.fall_time_constant - 1.0).abs() < 0.02, "{down}");
}
