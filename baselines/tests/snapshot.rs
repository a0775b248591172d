//! `VecEnv::snapshot` / `VecEnv::restore`: a restored env continues bit for bit as the
//! original, in every action mode (direct and residual with each baseline), with sensor noise
//! and delay, randomised plants and both autoreset modes; a refused restore changes nothing.

use env_core::{ActionMode, AutoReset, EnvConfig, EnvSnapshot, Randomization, VecEnv};

const N: usize = 5;

/// A deterministic action sequence in [-1.2, 1.2] (some clipped).
fn action(k: usize, i: usize) -> f32 {
    let x = ((k * 7919 + i * 104_729) % 1000) as f32 / 1000.0;
    2.4 * x - 1.2
}

/// Everything a step returns, as bits.
fn outputs(env: &VecEnv) -> Vec<u64> {
    let mut v: Vec<u64> = env
        .observations()
        .iter()
        .chain(env.final_observations())
        .map(|x| u64::from(x.to_bits()))
        .collect();
    v.extend(env.rewards().map(f64::to_bits));
    v.extend(env.terminated().map(u64::from));
    v.extend(env.truncated().map(u64::from));
    v.extend(env.base_currents().map(f64::to_bits));
    v.extend(env.jerks().map(f64::to_bits));
    for s in env.summaries() {
        v.extend(serde_json::to_string(&s).unwrap().bytes().map(u64::from));
    }
    v
}

fn config(mode: ActionMode, controller: &str, autoreset: AutoReset) -> EnvConfig {
    let mut c = EnvConfig {
        action_mode: mode,
        residual_controller: controller.into(),
        autoreset,
        randomization: Randomization::nominal(),
        time_limit: 0.12,
        threads: 1,
        ..EnvConfig::default()
    };
    c.sensors.position_noise = 2e-5;
    c.sensors.pressure_noise = 2e3;
    c.sensors.speed_noise = 0.5;
    c.sensors.delay = 2;
    c
}

fn check(mode: ActionMode, controller: &str, autoreset: AutoReset) {
    let cfg = config(mode, controller, autoreset);
    let mut a = baselines::make_env(cfg.clone(), N, 11).unwrap();
    a.reset(Some(3), None).unwrap();
    let mut k = 0;
    // Past the first episode end (time limit 0.12 s = 120 steps), so that autoreset,
    // summaries and fresh draws happen before and after the snapshot.
    for _ in 0..150 {
        let act: Vec<f32> = (0..N).map(|i| action(k, i)).collect();
        a.step(&act).unwrap();
        k += 1;
    }
    let snap = EnvSnapshot::from_json(&a.snapshot().to_json()).unwrap();
    let mut b = baselines::make_env(cfg, N, 999).unwrap();
    b.restore(&snap).unwrap();
    assert_eq!(
        outputs(&a),
        outputs(&b),
        "{controller}: outputs right after restore"
    );
    for step in 0..200 {
        let act: Vec<f32> = (0..N).map(|i| action(k, i)).collect();
        a.step(&act).unwrap();
        b.step(&act).unwrap();
        k += 1;
        assert_eq!(
            outputs(&a),
            outputs(&b),
            "{controller} {autoreset:?}: step {step} after restore"
        );
    }
}

#[test]
fn direct_mode_continues_bit_identically() {
    check(ActionMode::Direct, "backstepping", AutoReset::NextStep);
    check(ActionMode::Direct, "backstepping", AutoReset::SameStep);
}

#[test]
fn residual_modes_continue_bit_identically() {
    for name in baselines::BASELINES {
        check(ActionMode::Residual, name, AutoReset::NextStep);
    }
    check(ActionMode::Residual, "backstepping", AutoReset::SameStep);
}

#[test]
fn refused_restore_changes_nothing() {
    let cfg = config(ActionMode::Residual, "pi", AutoReset::NextStep);
    let mut a = baselines::make_env(cfg.clone(), N, 1).unwrap();
    for k in 0..10 {
        a.step(&[action(k, 0); N]).unwrap();
    }
    let snap = a.snapshot();
    let before = outputs(&a);
    // Other size.
    let mut small = baselines::make_env(cfg.clone(), N - 1, 1).unwrap();
    assert!(small.restore(&snap).is_err());
    // Other configuration.
    let mut other_cfg = cfg.clone();
    other_cfg.time_limit = 0.2;
    let mut other = baselines::make_env(other_cfg, N, 1).unwrap();
    let other_before = outputs(&other);
    assert!(other.restore(&snap).is_err());
    assert_eq!(outputs(&other), other_before);
    // A bad controller state in the last env: the envs before it are rolled back.
    let mut json: serde_json::Value = serde_json::from_str(&snap.to_json()).unwrap();
    json["slots"][N - 1]["controller"] = serde_json::json!({"bogus": 1});
    let bad = EnvSnapshot::from_json(&json.to_string()).unwrap();
    let mut c = baselines::make_env(cfg, N, 1).unwrap();
    for k in 0..10 {
        c.step(&[action(k, 0); N]).unwrap();
    }
    let c_snap = c.snapshot();
    assert!(c.restore(&bad).is_err());
    assert_eq!(c.snapshot(), c_snap);
    assert_eq!(outputs(&a), before);
    // Garbage text.
    assert!(EnvSnapshot::from_json("{\"config\": 1}").is_err());
}
