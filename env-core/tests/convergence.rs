//! Step-size convergence of the plant integrator on the Fig. 6 open-loop profile (docs/MODEL.md §3,
//! the model-validation run; the scheme is described in `env-core/src/plant/mod.rs`).
//!
//! The same profile is run with the default sub-step `h`, with `h/2` and with `h/16`. For every
//! CSV signal the largest deviation over the trajectory, relative to the signal's range in the
//! finest run, must stay below 0.1 % (h vs h/2) and below 0.5 % (h vs h/16). The driveline's
//! sub-step `H` is divided with `h`; a third test bounds what the multi-rate step (`H = 2·h`)
//! changes against the single-rate one (`H = h`).

use env_core::params::InitialActuator;
use env_core::profile::{simulate_open_loop, CurrentProfile};
use env_core::{Params, PlantState};

/// The CSV columns of `clutch-sim open-loop`, without `t`.
const SIGNALS: &[&str] = &[
    "i_c",
    "f_m",
    "x_v",
    "v_v",
    "q_1",
    "p_1",
    "q_2",
    "p_2",
    "x_c1",
    "v_c1",
    "f_b",
    "x_c2",
    "v_c2",
    "n_c",
    "mu",
    "T_c",
    "omega_e",
    "omega_c2",
    "omega_g",
    "omega_w",
    "theta_cg",
    "theta_gw",
    "temp_surface",
    "temp_body",
];

const PERIOD: f64 = 1e-3;

/// One trajectory: `[signal][period]`.
fn run(substep_divisor: f64) -> Vec<Vec<f64>> {
    let mut p = Params::default();
    p.numerics.max_substep /= substep_divisor;
    p.numerics.max_driveline_substep /= substep_divisor;
    run_with(p)
}

/// The Fig. 6 profile from a closed clutch with `p`'s numerics.
fn run_with(mut p: Params) -> Vec<Vec<f64>> {
    p.scenario.initial_actuator = InitialActuator::Closed;
    let profile = CurrentProfile::builtin("fig6").unwrap();
    let states = simulate_open_loop(p, &profile, PERIOD, profile.duration()).unwrap();
    let index: Vec<usize> = SIGNALS
        .iter()
        .map(|s| PlantState::index_of(s).unwrap_or_else(|| panic!("no signal {s}")))
        .collect();
    let mut out = vec![Vec::with_capacity(states.len()); SIGNALS.len()];
    let mut values = vec![0.0; PlantState::LEN];
    for s in &states {
        s.write(|k, v| values[k] = v);
        for (col, &k) in out.iter_mut().zip(&index) {
            col.push(values[k]);
        }
    }
    out
}

/// `(max|a − b| / range(reference), period of the maximum)` per signal; `None` where the
/// reference range is zero.
fn relative_errors(
    a: &[Vec<f64>],
    b: &[Vec<f64>],
    reference: &[Vec<f64>],
) -> Vec<Option<(f64, usize)>> {
    a.iter()
        .zip(b)
        .zip(reference)
        .map(|((a, b), r)| {
            assert_eq!(a.len(), b.len());
            let (lo, hi) = r
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                    (lo.min(v), hi.max(v))
                });
            let range = hi - lo;
            if range <= 0.0 {
                return None;
            }
            let (k, dev) = a
                .iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .enumerate()
                .fold((0, 0.0), |m, (k, d)| if d > m.1 { (k, d) } else { m });
            Some((dev / range, k))
        })
        .collect()
}

#[test]
fn fig6_converges_in_the_substep() {
    let h = Params::default().numerics.max_substep;
    let coarse = run(1.0);
    let half = run(2.0);
    let fine = run(16.0);
    let e_half = relative_errors(&coarse, &half, &fine);
    let e_fine = relative_errors(&coarse, &fine, &fine);

    println!("step-size convergence, Fig. 6 profile, h = {h:e} s (errors in % of the h/16 range)");
    println!(
        "{:>10} {:>12} {:>8} {:>12} {:>8} {:>12}",
        "signal", "h vs h/2", "at t [s]", "h vs h/16", "at t [s]", "range"
    );
    let mut failures = Vec::new();
    for (k, name) in SIGNALS.iter().enumerate() {
        match (e_half[k], e_fine[k]) {
            (Some((a, ka)), Some((b, kb))) => {
                let (lo, hi) = fine[k]
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                        (lo.min(v), hi.max(v))
                    });
                println!(
                    "{name:>10} {:>11.4}% {:>8.3} {:>11.4}% {:>8.3} {:>12.4e}",
                    100.0 * a,
                    ka as f64 * PERIOD,
                    100.0 * b,
                    kb as f64 * PERIOD,
                    hi - lo
                );
                if a >= 1e-3 {
                    failures.push(format!(
                        "{name}: h vs h/2 = {:.4} % (limit 0.1 %)",
                        100.0 * a
                    ));
                }
                if b >= 5e-3 {
                    failures.push(format!(
                        "{name}: h vs h/16 = {:.4} % (limit 0.5 %)",
                        100.0 * b
                    ));
                }
            }
            _ => println!("{name:>10}   skipped: zero range in the h/16 run"),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("; "));
}

/// The new states converge too: the map engine and the TCU of the upshift task on the Fig. 6
/// profile (plate released and re-clamped; the engine torque responds to the TCU's requests
/// and the engine is synchronised by the clutch).
#[test]
fn map_engine_and_tcu_converge_in_the_substep() {
    const ENGINE: &[&str] = &[
        "omega_e", "omega_c2", "T_c", "T_e", "T_air", "T_req", "governor",
    ];
    let run = |divisor: f64| -> Vec<Vec<f64>> {
        let mut p = Params::for_task(env_core::params::Task::Upshift);
        p.scenario.initial_actuator = InitialActuator::Closed;
        p.numerics.max_substep /= divisor;
        p.numerics.max_driveline_substep /= divisor;
        let profile = CurrentProfile::builtin("fig6").unwrap();
        let states = simulate_open_loop(p, &profile, PERIOD, profile.duration()).unwrap();
        let mut values = vec![0.0; PlantState::LEN];
        let mut out = vec![Vec::new(); ENGINE.len()];
        for s in &states {
            s.write(|k, v| values[k] = v);
            for (col, name) in out.iter_mut().zip(ENGINE) {
                col.push(values[PlantState::index_of(name).unwrap()]);
            }
        }
        out
    };
    let (coarse, half, fine) = (run(1.0), run(2.0), run(16.0));
    let e_half = relative_errors(&coarse, &half, &fine);
    let e_fine = relative_errors(&coarse, &fine, &fine);
    for (k, name) in ENGINE.iter().enumerate() {
        if let (Some((a, _)), Some((b, _))) = (e_half[k], e_fine[k]) {
            println!(
                "{name:>10} h vs h/2 {:.4} %, h vs h/16 {:.4} %",
                100.0 * a,
                100.0 * b
            );
            assert!(a < 1e-3 && b < 5e-3, "{name}: {a} {b}");
        } else {
            println!("{name:>10} constant");
        }
    }
}

/// The default multi-rate step (driveline and engine at `H = 2·h` under the chain's mean clamp load)
/// against the single-rate one (`H = h`): every signal within the h vs h/2 bound, on the
/// Fig. 6 profile and on the upshift's map engine and TCU.
#[test]
fn the_multirate_driveline_keeps_every_signal_within_the_bound() {
    for task in [
        env_core::params::Task::Engagement,
        env_core::params::Task::Upshift,
    ] {
        let multi = Params::for_task(task);
        let h = multi.numerics.max_substep;
        let ratio = multi.numerics.max_driveline_substep / h;
        assert!((ratio - 2.0).abs() < 1e-9, "default H/h = {ratio}");
        let mut single = multi.clone();
        single.numerics.max_driveline_substep = h;
        let (a, b) = (run_with(multi), run_with(single));
        for (k, e) in relative_errors(&a, &b, &b).into_iter().enumerate() {
            if let Some((e, at)) = e {
                println!(
                    "{task:?} {:>12} H = 2h vs H = h {:.4} % at {:.3} s",
                    SIGNALS[k],
                    100.0 * e,
                    at as f64 * PERIOD
                );
                assert!(
                    e < 1e-3,
                    "{task:?} {}: {:.4} % (limit 0.1 %)",
                    SIGNALS[k],
                    100.0 * e
                );
            }
        }
    }
}
