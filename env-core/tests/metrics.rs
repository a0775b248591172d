//! Every engagement metric (docs/MODEL.md §5) on a hand-computable case.

use env_core::metrics::{LockCriteria, MetricsAccumulator, Sample, JERK_FILTER_TIME};
use env_core::params::{InitialActuator, Params};
use env_core::plant::PlantModel;

const T: f64 = 1e-3;

/// Feeds `n` samples built by `f(t)`; returns the accumulator.
fn feed(n: usize, f: impl Fn(f64) -> Sample) -> MetricsAccumulator {
    let mut m = MetricsAccumulator::new(LockCriteria::default(), T);
    let first = f(0.0);
    m.start(first.omega_e, first.accel);
    for k in 1..=n {
        m.push(&f(k as f64 * T));
    }
    m
}

fn base(t: f64) -> Sample {
    Sample {
        t,
        slip: 100.0,
        omega_e: 400.0,
        omega_w: 30.0,
        ..Default::default()
    }
}

#[test]
fn engagement_time_is_the_first_sample_of_the_held_lock() {
    // Slip falls to 0 at t = 0.300 s and stays: lock held from 0.300, confirmed at 0.350.
    let m = feed(1000, |t| Sample {
        slip: if t < 0.2995 { 50.0 } else { 0.2 },
        ..base(t)
    });
    let r = m.finish();
    assert!(r.locked);
    assert!(
        (r.engagement_time.unwrap() - 0.300).abs() < 1e-9,
        "{:?}",
        r.engagement_time
    );
    // A dip shorter than the hold time is not a lock.
    let m = feed(1000, |t| Sample {
        slip: if (0.3..0.33).contains(&t) { 0.2 } else { 50.0 },
        ..base(t)
    });
    assert!(!m.finish().locked);
}

#[test]
fn jerk_of_an_acceleration_ramp() {
    // a = J·t: after the filter's transient (τ = 10 ms) the jerk is J; peak = J, RMS ≈ J.
    let jr = 7.0;
    let m = feed(2000, |t| Sample {
        accel: jr * t,
        ..base(t)
    });
    let r = m.finish();
    assert!((r.peak_jerk - jr).abs() < 1e-6 * jr, "{}", r.peak_jerk);
    // RMS over 2 s loses ≈ τ/(2 s)·(3/2)... bound it loosely from below and exactly above.
    assert!(
        r.rms_jerk <= jr && r.rms_jerk > jr * (1.0 - 2.0 * JERK_FILTER_TIME / 2.0),
        "{}",
        r.rms_jerk
    );
}

#[test]
fn shuffle_of_a_known_oscillation_and_lurch_of_a_step() {
    // Locked from 0.2 s; then wheel speed 30 + 2·t + 0.3·sin(2π·5·t): detrended peak-to-peak
    // over the settle window (3 whole periods) = 0.6 rad/s → 2 % of the 30.4 rad/s at lock.
    // The acceleration steps from 1.0 to 0.4 m/s² at lock: lurch = −0.6 m/s².
    let lock = 0.2;
    let m = feed(1200, |t| Sample {
        slip: if t < lock - 1e-9 { 20.0 } else { 0.0 },
        omega_w: 30.0
            + 2.0 * t
            + if t >= lock {
                0.3 * (std::f64::consts::TAU * 5.0 * (t - lock)).sin()
            } else {
                0.0
            },
        accel: if t < lock - 1e-9 { 1.0 } else { 0.4 },
        ..base(t)
    });
    let r = m.finish();
    let wheel_at_lock =
        30.0 + 2.0 * (lock + 0.05) + 0.3 * (std::f64::consts::TAU * 5.0 * 0.05).sin();
    let expected = 100.0 * 0.6 / wheel_at_lock;
    let got = r.shuffle.expect("settle window seen");
    assert!(
        (got - expected).abs() < 0.03 * expected,
        "shuffle {got} vs {expected}"
    );
    assert!((r.lurch.unwrap() + 0.6).abs() < 1e-9, "lurch {:?}", r.lurch);
}

#[test]
fn minimum_engine_speed_and_clamp_load_tracking() {
    // Engine speed dips to 250 rad/s at t = 0.5 s; n_c − n_cd = 30 N throughout, reference
    // present only for the first half: RMS error = 30 N.
    let m = feed(1000, |t| Sample {
        omega_e: 250.0 + 1000.0 * (t - 0.5).abs(),
        clamp_load: 1030.0,
        clamp_load_ref: (t < 0.5).then_some(1000.0),
        ..base(t)
    });
    let r = m.finish();
    assert!((r.min_engine_speed - 250.0).abs() < 1e-9);
    assert!((r.clamp_load_rms_error.unwrap() - 30.0).abs() < 1e-9);
    assert!((r.duration - 1.0).abs() < 1e-9);
}

#[test]
fn dissipated_energy_of_a_constant_slip() {
    // A huge engine inertia and vehicle mass (no road load) hold both speeds: constant slip,
    // constant clamp load, so E = T_c·ω_rel·t exactly as integrated by the plant's ledger.
    let mut p = Params::default();
    p.scenario.initial_actuator = InitialActuator::Closed;
    p.driveline.engine_inertia = 1e12;
    p.driveline.vehicle_mass = 1e12;
    p.driveline.rolling_coefficient = 0.0;
    p.driveline.drag_area = 0.0;
    // Constant μ: the 50 kW of this slip heat the surface past the fade onset (200 °C) within
    // the run, so fade is switched off here.
    p.friction.fade_rate = 0.0;
    let model = PlantModel::new(p, T).unwrap();
    let mut s = model.initial_state();
    // Let the disc-gearbox torsional transient (≈ 13 Hz, decay 10 1/s) die out first.
    for _ in 0..1500 {
        model.step(&mut s, 0.0);
    }
    let (e0, t0) = (s.friction_loss, s.t);
    for _ in 0..200 {
        model.step(&mut s, 0.0);
    }
    let slip = s.omega_e - s.omega_c2;
    let expected = s.t_c * slip * (s.t - t0);
    let got = s.friction_loss - e0;
    println!("E = {got:.3} J, T_c·ω_rel·t = {expected:.3} J");
    assert!((got - expected).abs() < 1e-3 * expected);
}
