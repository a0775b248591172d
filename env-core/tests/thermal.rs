//! Lining heat and friction (docs/MODEL.md §6.5): the heat balance of an engagement closes, the
//! μ slope decides whether a slipping hold self-excites (judder), and carried temperatures
//! rise over repeated launches. (Fade itself is a unit test in `friction.rs`.)

use env_core::params::{InitialActuator, Task};
use env_core::{ActionMode, AutoReset, EnvConfig, Params, PlantModel, VecEnv};

const PERIOD: f64 = 1e-3;

/// Heat into the nodes + convected = dissipated (the friction loss the driveline booked).
#[test]
fn heat_balance_of_an_engagement_closes() {
    for initial in [InitialActuator::Open, InitialActuator::Closed] {
        let mut p = Params::default();
        p.scenario.initial_actuator = initial;
        let m = PlantModel::new(p, PERIOD).unwrap();
        let s0 = m.initial_state();
        let mut s = s0;
        for _ in 0..1500 {
            m.step(&mut s, 0.0);
        }
        let th = m.thermal().params();
        let stored = th.surface_capacity * (s.temp_surface - s0.temp_surface)
            + th.body_capacity * (s.temp_body - s0.temp_body);
        let convected = s.heat_convected - s0.heat_convected;
        let dissipated = s.friction_loss - s0.friction_loss;
        let residual = (stored + convected - dissipated) / dissipated;
        println!(
            "{initial:?}: dissipated {dissipated:.1} J, stored {stored:.1} J, convected {convected:.3} J, \
             T_s {:.1} °C, T_b {:.2} °C, residual {:.2e}",
            s.temp_surface, s.temp_body, residual
        );
        assert!(dissipated > 1e3, "no engagement");
        assert!(
            s.temp_surface > s0.temp_surface + 5.0,
            "the surface did not heat"
        );
        assert!(residual.abs() < 1e-3, "heat balance residual {residual}");
    }
}

/// Oscillation amplitude of `x` over `[from, to)` periods: the largest deviation from its
/// moving average over `window` periods.
fn amplitude(x: &[f64], from: usize, to: usize, window: usize) -> f64 {
    (from..to)
        .map(|k| {
            let lo = k - window / 2;
            let mean = x[lo..lo + window].iter().sum::<f64>() / window as f64;
            (x[k] - mean).abs()
        })
        .fold(0.0, f64::max)
}

/// A slipping hold at constant current (0 A: clamped from the start, slipping at 165 rad/s),
/// the engine torque held at the clutch torque so that the slip only drifts (by the vehicle's
/// acceleration); returns the oscillation amplitude of the disc speed early and late.
fn slipping_hold(slope: f64) -> (f64, f64) {
    let mut p = Params::default();
    p.scenario.initial_actuator = InitialActuator::Closed;
    p.friction.slope = slope;
    // A dynamometer instead of the engine (1000 kg m²): the engine speed stays put, so the
    // slope's static effect (a falling μ(v) lets a free engine flare or lock) is out of the
    // way and the driveline's torsional mode shows the dynamic one.
    p.driveline.engine_inertia = 1000.0;
    let probe = PlantModel::new(p.clone(), PERIOD).unwrap();
    let s0 = probe.initial_state();
    p.scenario.engine_torque = probe
        .friction()
        .torque(s0.omega_e - s0.omega_c2, s0.n_c, 0.0);
    let m = PlantModel::new(p, PERIOD).unwrap();
    let mut s = m.initial_state();
    let mut disc = Vec::new();
    for _ in 0..400 {
        m.step(&mut s, 0.0);
        disc.push(s.omega_c2);
    }
    // The torsional mode of disc and gearbox against the vehicle: ≈ 12.5 Hz (80 ms); the first
    // window follows the clamp's initial kick.
    let w = 80;
    (amplitude(&disc, 60, 140, w), amplitude(&disc, 250, 330, w))
}

#[test]
fn negative_mu_slope_self_excites_a_slipping_hold() {
    // −0.002 (the glazed range's end) is printed only: on this driveline the threshold of
    // self-excitation lies near −0.006 at this load.
    for slope in [-0.008, -0.002, 0.008] {
        let (early, late) = slipping_hold(slope);
        println!(
            "slope {slope}: disc-speed oscillation {early:.4} → {late:.4} rad/s ({:.2}×)",
            late / early
        );
        if slope == -0.008 {
            assert!(late > 1.2 * early, "did not self-excite: {early} → {late}");
        } else if slope > 0.0 {
            assert!(late < 0.5 * early, "did not decay: {early} → {late}");
        }
    }
}

/// Repeated launches (open-loop ramp of the current) with `carry_temperatures`: every episode
/// starts hotter than the one before; without it every episode starts at 60 °C.
#[test]
fn carried_temperatures_rise_over_repeated_launches() {
    let starts = |carry: bool| -> Vec<f64> {
        let mut c = EnvConfig::for_task(Task::Launch);
        c.action_mode = ActionMode::Direct;
        c.autoreset = AutoReset::SameStep;
        c.carry_temperatures = carry;
        c.threads = 1;
        let mut env = VecEnv::new(c, 1, 0, None).unwrap();
        let mut out = vec![env.batch().state(0).temp_surface];
        let mut k = 0usize;
        while out.len() < 4 {
            // Full current (open) for 0.1 s, then down to 0 A over 1.2 s.
            let t = k as f64 * PERIOD;
            let a = (1.0 - 2.0 * ((t - 0.1) / 1.2).clamp(0.0, 1.0)) as f32;
            env.step(&[a]).unwrap();
            k += 1;
            if let Some(summary) = env.summaries().next().flatten() {
                println!(
                    "carry {carry}: episode of {:.3} s, {:.0} J, failure {:?}",
                    summary.metrics.duration, summary.metrics.dissipated_energy, summary.failure
                );
                out.push(env.batch().state(0).temp_surface);
                k = 0;
            }
        }
        out
    };
    let carried = starts(true);
    let fresh = starts(false);
    println!("surface temperature at the episodes' starts: carried {carried:?}, fresh {fresh:?}");
    assert!(carried.windows(2).all(|w| w[1] > w[0] + 1.0), "{carried:?}");
    assert!(fresh.iter().all(|&t| t == fresh[0]), "{fresh:?}");
}
