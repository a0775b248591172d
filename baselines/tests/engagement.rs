//! Closed-loop engagements with the baselines (issue: backstepping baseline).
//!
//! Nominal plant: backstepping locks up smoothly, with shuffle within the paper's 8 %
//! (Fig. 8), the clamp load tracking its reference (Fig. 7) and no stall. Randomised plants
//! (nominal ranges of `env_core::randomization`): success rates and metric distributions of the
//! three baselines; backstepping must succeed on at least 95 %.

use baselines::evaluation::{markdown_table, run_baseline, Report};
use env_core::{ActionMode, AutoReset, EnvConfig, Randomization};

#[test]
fn backstepping_engages_the_nominal_plant_smoothly() {
    let cfg = EnvConfig {
        action_mode: ActionMode::Residual,
        autoreset: AutoReset::Disabled,
        threads: 1,
        ..Default::default()
    };
    let mut env = baselines::make_env(cfg, 1, 0).unwrap();
    let full_load = {
        let m = env.batch().model(0);
        m.plate().clamp_load(m.plate().equilibrium(0.0))
    };
    let mut worst_tracking: f64 = 0.0;
    let summary = loop {
        env.step(&[0.0]).unwrap();
        let n_c = env.batch().state(0).n_c;
        if let Some(n_cd) = env.clamp_load_refs().next().flatten() {
            // Compare where the controller still ramps (not the final dump to full load).
            if n_cd < 0.98 * full_load {
                worst_tracking = worst_tracking.max((n_c - n_cd).abs());
            }
        }
        if let Some(s) = env.summaries().next().flatten() {
            break *s;
        }
    };
    let m = summary.metrics;
    println!("{}", serde_json::to_string_pretty(&summary).unwrap());
    println!("worst clamp-load tracking error during the ramp: {worst_tracking:.0} N");
    assert!(summary.success && summary.failure.is_none(), "{summary:?}");
    assert!(m.locked && m.engagement_time.unwrap() < 0.7);
    assert!(m.shuffle.unwrap() <= 8.0, "shuffle {:?} %", m.shuffle);
    assert!(m.min_engine_speed > EnvConfig::default().limits.idle_speed);
    let rms = m.clamp_load_rms_error.unwrap();
    assert!(
        rms < 0.05 * full_load,
        "clamp-load RMS error {rms} N of {full_load} N"
    );
    assert!(
        worst_tracking < 0.12 * full_load,
        "worst tracking error {worst_tracking} N"
    );
}

#[test]
fn baselines_over_200_randomised_plants() {
    let cfg = EnvConfig {
        randomization: Randomization::nominal(),
        ..Default::default()
    };
    let mut reports = Vec::new();
    for &name in baselines::BASELINES {
        let episodes = run_baseline(cfg.clone(), name, 200, 2024).unwrap();
        reports.push((name, Report::of(&episodes)));
    }
    println!("{}", markdown_table(&reports));
    let bs = &reports[0].1;
    assert_eq!(reports[0].0, "backstepping");
    assert!(
        bs.success_rate >= 0.95,
        "backstepping success rate {}",
        bs.success_rate
    );
    assert_eq!(bs.episodes, 200);
}
