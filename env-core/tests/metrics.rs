//! Every engagement metric (docs/MODEL.md §5) and every term of the engagement cost on a
//! hand-computable case; the default reward's episode sum is minus the cost.

use env_core::metrics::{
    CostWeights, EngagementMetrics, LockCriteria, MetricsAccumulator, Sample, JERK_FILTER_TIME,
};
use env_core::params::{InitialActuator, Params};
use env_core::plant::PlantModel;
use env_core::{AutoReset, EnvConfig, VecEnv};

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
    // A dynamometer's engine inertia and the heaviest plausible vehicle (no road load) nearly
    // hold both speeds: a slowly drifting slip at a constant clamp load, so E is the
    // trapezoid of T_c·ω_rel over the window, as integrated by the plant's ledger.
    let mut p = Params::default();
    p.scenario.initial_actuator = InitialActuator::Closed;
    p.driveline.engine_inertia = 1e3;
    p.driveline.vehicle_mass = 1e5;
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
    let power = |s: &env_core::PlantState| s.t_c * (s.omega_e - s.omega_c2);
    let (e0, t0, p0) = (s.friction_loss, s.t, power(&s));
    for _ in 0..200 {
        model.step(&mut s, 0.0);
    }
    let expected = 0.5 * (p0 + power(&s)) * (s.t - t0);
    let got = s.friction_loss - e0;
    println!("E = {got:.3} J, T_c·ω_rel·t = {expected:.3} J");
    assert!((got - expected).abs() < 1e-3 * expected);
}

#[test]
fn current_variation_of_a_chattering_current() {
    // The current toggles between 0.5 and 1.0 A every period: 999 jumps of 0.5 A in 1000
    // samples; a constant current has none.
    let m = feed(1000, |t| Sample {
        current: if ((t / T).round() as i64) % 2 == 0 {
            0.5
        } else {
            1.0
        },
        ..base(t)
    });
    let r = m.finish();
    assert!(
        (r.current_variation - 499.5).abs() < 1e-9,
        "{}",
        r.current_variation
    );
    let cost = CostWeights::default().cost(&r, false);
    assert!((cost.current_variation - 49.95).abs() < 1e-9);
    let calm = feed(1000, |t| Sample {
        current: 0.7,
        ..base(t)
    });
    assert_eq!(calm.finish().current_variation, 0.0);
}

#[test]
fn clamp_load_travel_and_reversals() {
    // 0 → 10 kN in 0.5 s, dips to 8 kN and back (0.1 s each way), holds: the travel beyond
    // one monotone sweep is 2·2 kN, two reversals. A monotone rise has neither, and a
    // ripple within the 50 N band is not a reversal.
    let load = |t: f64| {
        if t <= 0.5 {
            2e4 * t
        } else if t <= 0.6 {
            1e4 - 2e4 * (t - 0.5)
        } else if t <= 0.7 {
            8e3 + 2e4 * (t - 0.6)
        } else {
            1e4
        }
    };
    let r = feed(1000, |t| Sample {
        clamp_load: load(t),
        ..base(t)
    })
    .finish();
    assert!(
        (r.clamp_load_travel - 4e3).abs() < 1e-6,
        "{}",
        r.clamp_load_travel
    );
    assert_eq!(r.clamp_load_reversals, 2);
    let cost = CostWeights::default().cost(&r, false);
    assert!((cost.clamp_load_travel - 0.4).abs() < 1e-9);
    let rise = feed(1000, |t| Sample {
        clamp_load: 1e4 * t + 20.0 * (t * 1e3).sin(),
        ..base(t)
    })
    .finish();
    assert_eq!(rise.clamp_load_reversals, 0);
    let monotone = feed(1000, |t| Sample {
        clamp_load: 1e4 * t,
        ..base(t)
    })
    .finish();
    assert!(monotone.clamp_load_travel < 1e-6);
}

fn metrics() -> EngagementMetrics {
    EngagementMetrics {
        locked: true,
        engagement_time: Some(0.4),
        dissipated_energy: 2e3,
        peak_jerk: 110.0,
        rms_jerk: 30.0,
        shuffle: Some(1.0),
        lurch: Some(-0.5),
        min_engine_speed: 200.0,
        clamp_load_rms_error: None,
        duration: 1.05,
        time_above_limiter: 0.02,
        current_variation: 3.0,
        clamp_load_travel: 5e3,
        clamp_load_reversals: 4,
    }
}

#[test]
fn every_cost_term_by_hand() {
    let c = CostWeights::default().cost(&metrics(), false);
    // 0.4 s / 0.5 s; (30/10 − 1)·0.5; (110/10 − 1)·0.1; 0.5/1; 1 %/2 %; 3 A·0.1; 5 kN/10 kN;
    // 0.02 s/0.1 s; no failure. The energy is not charged (time is).
    let terms = [
        (c.time, 0.8),
        (c.rms_jerk, 1.0),
        (c.peak_jerk, 1.0),
        (c.lurch, 0.5),
        (c.shuffle, 0.5),
        (c.current_variation, 0.3),
        (c.clamp_load_travel, 0.5),
        (c.limiter, 0.2),
        (c.failure, 0.0),
    ];
    for (k, (got, want)) in terms.iter().enumerate() {
        assert!((got - want).abs() < 1e-12, "term {k}: {got} vs {want}");
    }
    assert!((c.total - 4.8).abs() < 1e-12, "{}", c.total);
    // Jerk under the bound costs nothing.
    let smooth = EngagementMetrics {
        peak_jerk: 9.0,
        rms_jerk: 4.0,
        ..metrics()
    };
    let s = CostWeights::default().cost(&smooth, false);
    assert_eq!((s.rms_jerk, s.peak_jerk), (0.0, 0.0));
}

#[test]
fn a_failed_episode_pays_the_charge_and_its_accrued_terms() {
    // A stall at 0.3 s without lock-up: slip time = the whole episode, no lurch or shuffle.
    let failed = EngagementMetrics {
        locked: false,
        engagement_time: None,
        shuffle: None,
        lurch: None,
        duration: 0.3,
        ..metrics()
    };
    let c = CostWeights::default().cost(&failed, true);
    assert!((c.time - 0.6).abs() < 1e-12);
    assert_eq!((c.lurch, c.shuffle, c.failure), (0.0, 0.0, 20.0));
    assert!((c.total - (20.0 + 0.6 + 1.0 + 1.0 + 0.3 + 0.5 + 0.2)).abs() < 1e-12);
}

/// Runs one episode of `actions(t)` in direct mode; returns the summed rewards and the
/// summary.
fn episode(actions: impl Fn(f64) -> f32) -> (f64, env_core::EpisodeSummary) {
    let config = EnvConfig {
        autoreset: AutoReset::Disabled,
        threads: 1,
        ..EnvConfig::for_task(env_core::params::Task::Upshift)
    };
    let mut env = VecEnv::new(config, 1, 0, None).unwrap();
    let mut sum = 0.0;
    for k in 0.. {
        env.step(&[actions(k as f64 * T)]).unwrap();
        sum += env.rewards().next().unwrap();
        if let Some(s) = env.summaries().next().unwrap() {
            return (sum, *s);
        }
    }
    unreachable!()
}

#[test]
fn the_default_reward_sums_to_minus_the_cost() {
    // A recorded engagement (the current falls from the dump edge to the minimum over
    // 0.4 s, then a chattering tail) and a failure (the clutch held open to the time limit).
    // Tolerance: 1e-9 relative (the sum of ≈ 1000 rounded increments).
    let (sum, s) = episode(|t| {
        if t < 0.4 {
            (0.1 - 2.75 * t) as f32
        } else if ((t / T).round() as i64) % 2 == 0 {
            -1.0
        } else {
            -0.8
        }
    });
    assert!(s.success, "{s:?}");
    assert!(
        s.metrics.current_variation > 10.0,
        "chattering tail charged"
    );
    assert!(s.cost.failure == 0.0 && s.cost.total > 0.0);
    assert!(
        (sum + s.cost.total).abs() < 1e-9 * s.cost.total,
        "return {sum} vs −J = {}",
        -s.cost.total
    );
    assert_eq!(s.episode_return, sum);
    let (sum, s) = episode(|_| 1.0);
    assert!(!s.success && !s.metrics.locked, "{s:?}");
    assert_eq!(s.cost.failure, 20.0);
    assert!(
        (sum + s.cost.total).abs() < 1e-9 * s.cost.total,
        "{sum} vs {}",
        s.cost.total
    );
}

#[test]
fn the_episode_record_names_every_field_once() {
    use env_core::metrics::{EngagementCost, COST_TERMS, METRICS};
    use std::collections::BTreeSet;
    let keys = |v: serde_json::Value| -> BTreeSet<String> {
        v.as_object().unwrap().keys().cloned().collect()
    };
    let names = |it: &mut dyn Iterator<Item = &'static str>| -> BTreeSet<String> {
        it.map(String::from).collect()
    };
    let fields = serde_json::to_value(EngagementMetrics::default()).unwrap();
    assert_eq!(keys(fields), names(&mut METRICS.iter().map(|m| m.name)));
    let weights = serde_json::to_value(CostWeights::default()).unwrap();
    let terms = names(&mut COST_TERMS.iter().map(|t| t.name));
    assert_eq!(keys(weights), terms);
    let mut cost = keys(serde_json::to_value(EngagementCost::default()).unwrap());
    assert!(cost.remove("total"));
    assert_eq!(cost, terms);
    for (t, (name, w)) in COST_TERMS.iter().zip(CostWeights::default().named()) {
        assert_eq!((t.name, t.weight), (name, w));
        assert!(t.scale > 0.0 && !t.formula.is_empty() && !t.label.is_empty());
    }
    // A summary of the previous layout (duration before the limiter time, no activity) loads.
    let old = r#"{"locked":true,"engagement_time":0.5,"dissipated_energy":1.0,"peak_jerk":2.0,
        "rms_jerk":1.0,"shuffle":null,"lurch":null,"min_engine_speed":300.0,
        "clamp_load_rms_error":null,"duration":1.0}"#;
    let m: EngagementMetrics = serde_json::from_str(old).unwrap();
    assert_eq!(
        (m.duration, m.time_above_limiter, m.clamp_load_reversals),
        (1.0, 0.0, 0)
    );
    // The total is the left-to-right sum of the terms in the record's order.
    let c = CostWeights::default().cost(&metrics(), true);
    assert_eq!(c.total, c.terms().into_iter().reduce(|a, b| a + b).unwrap());
}
