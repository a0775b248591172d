//! The over-pressure failure (docs/MODEL.md §6, "Pressure limits"): the water hammer of an
//! admissible command (the bearing hitting its 9 mm stop at full current, 58 bar in the chamber
//! with a 45 bar supply) does not end an episode as a failure, because the limit is the seal
//! rating (80 bar); a pressure above the limit still does (shown with the limit lowered).

use env_core::params::InitialActuator;
use env_core::profile::CurrentProfile;
use env_core::{AutoReset, EnvConfig, EpisodeSummary, Failure, VecEnv};

/// Runs one episode (closed at rest, direct current action from `current(t)`) to its end;
/// returns its summary and the largest chamber pressure \[Pa\] seen.
fn episode(max_pressure: Option<f64>, current: impl Fn(f64) -> f64) -> (EpisodeSummary, f64) {
    let mut c = EnvConfig {
        time_limit: 1.4,
        autoreset: AutoReset::Disabled,
        threads: 1,
        ..Default::default()
    };
    c.params.scenario.initial_actuator = InitialActuator::Closed;
    if let Some(p) = max_pressure {
        c.limits.max_pressure = p;
    }
    let solenoid = c.params.solenoid.clone();
    let mut env = VecEnv::new(c, 1, 0, None).unwrap();
    let mut peak: f64 = 0.0;
    for k in 0.. {
        let t = (k as f64 + 0.5) * 1e-3;
        let i_c = current(t);
        let a = 2.0 * (i_c - solenoid.current_min) / (solenoid.current_max - solenoid.current_min)
            - 1.0;
        env.step(&[a as f32]).unwrap();
        peak = peak.max(env.batch().state(0).p_2);
        if let Some(s) = env.summaries().next().flatten() {
            return (*s, peak);
        }
    }
    unreachable!()
}

#[test]
fn fig6_drive_is_no_over_pressure_failure() {
    let fig6 = CurrentProfile::builtin("fig6").unwrap();
    let (s, peak) = episode(None, |t| fig6.eval(t));
    println!(
        "Fig. 6: peak p_2 = {:.1} bar, failure {:?}",
        peak / 1e5,
        s.failure
    );
    assert!(
        peak > 56e5,
        "no water hammer above the old 56 bar limit: {peak} Pa"
    );
    assert_eq!(s.failure, None);
}

#[test]
fn full_current_is_no_over_pressure_failure() {
    let (s, peak) = episode(None, |_| 1.5);
    println!(
        "full current: peak p_2 = {:.1} bar, failure {:?}",
        peak / 1e5,
        s.failure
    );
    assert!(peak > 56e5, "no water hammer: {peak} Pa");
    assert_eq!(s.failure, None);
}

#[test]
fn pressure_above_the_limit_is_still_a_failure() {
    // The same full-current drive with the limit below its water hammer.
    let (s, peak) = episode(Some(50e5), |_| 1.5);
    println!(
        "limit 50 bar: peak p_2 = {:.1} bar, failure {:?}",
        peak / 1e5,
        s.failure
    );
    assert_eq!(s.failure, Some(Failure::OverPressure));
    assert!(
        peak > 50e5 && peak < 56e5,
        "ended at the first period above: {peak} Pa"
    );
}
