//! The settled actuation chain (`numerics.settle_tolerance`, `env-core/src/plant/settle.rs`): once a period's
//! first sub-step moves no chain value (solenoid to plate) by more than the tolerance, the
//! chain is held for the rest of the period and only the driveline and engine are stepped.
//!
//! Checked against the same runs with the chain stepped in every sub-step (tolerance 0): every
//! state variable stays within 1e-6 of its range (the step-size convergence bound is 1e-3),
//! and the chain is held in the locked tail of an engagement, so that the saving is real (both
//! can fail). The held fractions are printed (`-- --nocapture`).

use env_core::params::{InitialActuator, Task};
use env_core::profile::CurrentProfile;
use env_core::{ChainStep, Params, PlantModel, PlantState};

const PERIOD: f64 = 1e-3;

/// The trajectory (every value of `PlantState` per period) and whether each period held the
/// chain.
fn run(params: Params, current: &dyn Fn(f64) -> f64, periods: usize) -> (Vec<Vec<f64>>, Vec<bool>) {
    let model = PlantModel::new(params, PERIOD).unwrap();
    let mut s = model.initial_state();
    let mut out: Vec<Vec<f64>> = (0..PlantState::LEN)
        .map(|_| Vec::with_capacity(periods))
        .collect();
    let mut held = Vec::with_capacity(periods);
    for k in 0..periods {
        held.push(model.step(&mut s, current((k as f64 + 0.5) * PERIOD)) == ChainStep::Held);
        s.write(|i, v| out[i].push(v));
    }
    (out, held)
}

/// Largest deviation of each value between `a` and `b`, relative to its range in `b`
/// (absolute where the range is below 1e-300), with its name.
fn worst(a: &[Vec<f64>], b: &[Vec<f64>]) -> (f64, usize) {
    let mut worst = (0.0, 0);
    for (k, (a, b)) in a.iter().zip(b).enumerate() {
        let (lo, hi) = b
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        let range = if hi - lo > 1e-300 { hi - lo } else { 1.0 };
        let dev = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs() / range)
            .fold(0.0, f64::max);
        if dev > worst.0 {
            worst = (dev, k);
        }
    }
    worst
}

fn name(k: usize) -> String {
    let modes = env_core::params::MAX_LINE_MODES;
    match k.checked_sub(PlantState::NAMES.len()) {
        None => PlantState::NAMES[k].to_string(),
        Some(i) if i < modes => format!("line_p{i}"),
        Some(i) => format!("line_q{}", i - modes),
    }
}

/// Runs `params` with the default tolerance and with 0; checks the bound and returns which
/// periods held the chain.
fn check(label: &str, params: Params, current: &dyn Fn(f64) -> f64, periods: usize) -> Vec<bool> {
    assert!(params.numerics.settle_tolerance > 0.0);
    let (held_run, held) = run(params.clone(), current, periods);
    let mut exact = params;
    exact.numerics.settle_tolerance = 0.0;
    let (stepped_run, none) = run(exact, current, periods);
    assert!(
        none.iter().all(|h| !h),
        "{label}: a zero tolerance never holds the chain"
    );
    let (dev, k) = worst(&held_run, &stepped_run);
    let count = held.iter().filter(|&&h| h).count();
    println!(
        "{label}: chain held in {count} of {periods} periods (first at {:?} ms), largest deviation {dev:.2e} of the range ({})",
        held.iter().position(|&h| h),
        name(k)
    );
    assert!(
        dev <= 1e-6,
        "{label}: {} deviates by {dev:e} of its range",
        name(k)
    );
    held
}

/// Fraction of held periods in `held[from..]`.
fn held_fraction(held: &[bool], from: usize) -> f64 {
    let tail = &held[from..];
    tail.iter().filter(|&&h| h).count() as f64 / tail.len() as f64
}

#[test]
fn the_benchmark_engagement_holds_its_locked_tail_and_keeps_every_state() {
    // `benches/step.rs`: open start, 0.5 A (dump side); the benchmark's episodes last 1 s.
    let held = check("engagement 0.5 A", Params::default(), &|_| 0.5, 2000);
    let tail = held_fraction(&held, 1000);
    assert!(tail >= 0.99, "held in {tail} of the second second only");
    assert!(!held[0], "the first period moves the chain");
}

#[test]
fn the_fig6_profile_keeps_every_state() {
    let mut p = Params::default();
    p.scenario.initial_actuator = InitialActuator::Closed;
    let profile = CurrentProfile::builtin("fig6").unwrap();
    let periods = (profile.duration() / PERIOD).round() as usize;
    check("fig6", p, &|t| profile.eval(t), periods);
}

#[test]
fn an_upshift_with_the_map_engine_holds_after_lock_up_and_keeps_every_state() {
    // Open until 50 ms, then a ramp to the closed end over 0.3 s: the TCU cuts and restores
    // the engine torque while the chain rests after the ramp.
    let ramp = |t: f64| {
        let hold = 1.1;
        if t < 0.05 {
            1.5
        } else {
            (hold * (1.0 - (t - 0.05) / 0.3)).max(0.0)
        }
    };
    let held = check("upshift ramp", Params::for_task(Task::Upshift), &ramp, 2000);
    let tail = held_fraction(&held, 1500);
    assert!(tail >= 0.99, "held in {tail} of the last 0.5 s only");
}
