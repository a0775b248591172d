//! Property test of numerical robustness (docs/MODEL.md §2 integration requirements; domain
//! randomisation of `scenario/randomization.rs`): over more than 10⁶ admissible control periods of
//! randomised plants, from random initial actuator states, under random coil currents (up to
//! 0.5 A outside the range, which the plant clips) held for random durations, no state value
//! ever becomes NaN or infinite (and the hard limits, end stops and `p_2 ≥ p_0`, hold).

use env_core::params::{InitialActuator, Task};
use env_core::rng::env_rng;
use env_core::{Batch, Params, PlantState, Randomization};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};
use rand::Rng;
use std::sync::atomic::{AtomicU64, Ordering};

const CASES: u32 = 20;
const ENVS: usize = 16;
const STEPS: usize = 3200;
const PERIOD: f64 = 1e-3;
/// Longest hold of one random current [periods].
const MAX_HOLD: u32 = 300;

/// Names of the non-finite values of a state (scalars by name, line modes by index).
fn non_finite(s: &PlantState) -> Vec<String> {
    let mut bad = Vec::new();
    s.write(|k, v| {
        if !v.is_finite() {
            let name = PlantState::NAMES.get(k).map_or_else(
                || format!("line[{}]", k - PlantState::NAMES.len()),
                |n| n.to_string(),
            );
            bad.push(format!("{name} = {v}"));
        }
    });
    bad
}

/// One case: a batch of randomised plants driven by random held currents.
fn run_case(seed: u64) -> Result<u64, TestCaseError> {
    run_tasks_case(seed, false)
}

/// One case; with `tasks`, env `i` runs task `i % 4` drawn from the task's ranges, with its
/// engine's time constants, governor gains and limiter speeds drawn too.
fn run_tasks_case(seed: u64, tasks: bool) -> Result<u64, TestCaseError> {
    const TASKS: [Task; 4] = [
        Task::Engagement,
        Task::Upshift,
        Task::Downshift,
        Task::Launch,
    ];
    let base = Params::default();
    let nominal = Randomization::nominal();
    let base = &base;
    // Streams 0..ENVS draw the plants; ENVS.. drive the inputs (independent streams).
    let params: Vec<Params> = (0..ENVS as u64)
        .map(|i| {
            let mut p = if tasks {
                let task = TASKS[i as usize % 4];
                let mut p = Randomization::for_task(task)
                    .sample(&Params::for_task(task), &mut env_rng(seed, i))
                    .unwrap();
                let mut r = env_rng(seed, 3_000 + i);
                let e = &mut p.engine;
                e.rise_time_constant = r.gen_range(0.01..0.5);
                e.fall_time_constant = r.gen_range(0.005..0.1);
                e.idle_gain = r.gen_range(0.0..5.0);
                e.idle_integral_gain = r.gen_range(0.0..20.0);
                e.limiter_restore_speed = r.gen_range(400.0..700.0);
                e.limiter_cut_speed = e.limiter_restore_speed + r.gen_range(1.0..50.0);
                p.tcu.cut_torque = r.gen_range(-100.0..100.0);
                p.tcu.sync_torque = r.gen_range(-100.0..100.0);
                p.validate().unwrap();
                p
            } else {
                nominal.sample(base, &mut env_rng(seed, i)).unwrap()
            };
            let mut r = env_rng(seed, 1_000 + i);
            p.scenario.initial_actuator = match r.gen_range(0..3) {
                0 => InitialActuator::Closed,
                1 => InitialActuator::Open,
                _ => InitialActuator::KissPoint,
            };
            p
        })
        .collect();
    let mut batch = Batch::new(params, PERIOD, 1).unwrap();
    let mut drivers: Vec<_> = (0..ENVS as u64).map(|i| env_rng(seed, 2_000 + i)).collect();
    let (lo, hi) = (
        base.solenoid.current_min - 0.5,
        base.solenoid.current_max + 0.5,
    );
    let mut currents = [0.0; ENVS];
    let mut hold_left = [0u32; ENVS];
    for step in 0..STEPS {
        for ((r, i_c), left) in drivers.iter_mut().zip(&mut currents).zip(&mut hold_left) {
            if *left == 0 {
                *i_c = r.gen_range(lo..=hi);
                *left = r.gen_range(1..=MAX_HOLD);
            }
            *left -= 1;
        }
        batch.step(&currents).unwrap();
        for (i, i_c) in currents.iter().enumerate() {
            let s = batch.state(i);
            if !s.is_finite() {
                return Err(TestCaseError::fail(format!(
                    "seed {seed}, env {i}, period {step}, i_c = {i_c}: {} (params {:?})",
                    non_finite(&s).join(", "),
                    batch.model(i).params()
                )));
            }
            let p = batch.model(i).params();
            // The hard limits of docs/MODEL.md §2 hold too: spool and bearing between their stops,
            // plate below its lift stop, no cavitation.
            let limits = [
                ("x_v", s.x_v.abs() <= p.valve.stroke),
                ("x_c1", (0.0..=p.actuator.bearing_travel).contains(&s.x_c1)),
                ("x_c2", s.x_c2 <= p.plate.lift_stop),
                ("p_2", s.p_2 >= p.valve.tank_pressure),
            ];
            if let Some((name, _)) = limits.iter().find(|(_, ok)| !ok) {
                return Err(TestCaseError::fail(format!(
                    "seed {seed}, env {i}, period {step}: {name} out of its limits: {s:?}"
                )));
            }
        }
    }
    Ok((ENVS * STEPS) as u64)
}

#[test]
fn no_nan_or_infinity_over_a_million_random_steps() {
    let mut runner = TestRunner::new(Config {
        cases: CASES,
        // Each case costs ~1 s: keep shrinking short, and write no regression file.
        max_shrink_iters: 16,
        failure_persistence: None,
        ..Config::default()
    });
    let total = AtomicU64::new(0);
    let result = runner.run(&any::<u64>(), |seed| {
        let n = run_case(seed)?;
        total.fetch_add(n, Ordering::Relaxed);
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    let total = total.into_inner();
    println!("{CASES} cases × {ENVS} envs × {STEPS} periods = {total} finite steps");
    assert!(total >= 1_000_000, "only {total} steps checked");
}

/// The same property on the tasks with the map engine and the TCU (random engine settings).
#[test]
fn no_nan_or_infinity_on_the_tasks() {
    let mut runner = TestRunner::new(Config {
        cases: 5,
        max_shrink_iters: 16,
        failure_persistence: None,
        ..Config::default()
    });
    let result = runner.run(&any::<u64>(), |seed| run_tasks_case(seed, true).map(|_| ()));
    if let Err(e) = result {
        panic!("{e}");
    }
}
