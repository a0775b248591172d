//! The TCU slip-control baseline locks every nominal task without stall or limiter time, and
//! baseline settings are validated with named errors.

use baselines::evaluation::run_baseline;
use env_core::params::Task;
use env_core::{EnvConfig, Error};

#[test]
fn slip_control_locks_every_nominal_task() {
    for task in [Task::Upshift, Task::Downshift, Task::Launch] {
        let config = EnvConfig {
            threads: 1,
            ..EnvConfig::for_task(task)
        };
        let s = run_baseline(config, "slip_control", 1, 0).unwrap()[0];
        println!("{task:?}: {:?} J = {:.3}", s.metrics, s.cost.total);
        assert!(s.success, "{task:?}: {s:?}");
        assert!(s.failure.is_none(), "{task:?}: {:?}", s.failure);
        assert_eq!(s.metrics.time_above_limiter, 0.0, "{task:?}");
    }
}

#[test]
fn bad_settings_are_named() {
    let bad = |name: &str, settings: serde_json::Value| match baselines::factory_with(
        name,
        &settings,
        "residual_settings",
    ) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("{name} accepted {settings}"),
    };
    let e = bad("backstepping", serde_json::json!({"k_q": 1.0}));
    assert!(
        e.contains("residual_settings.k_q") && e.contains("k_x"),
        "{e}"
    );
    let e = bad("slip_control", serde_json::json!({"k_slip": "fast"}));
    assert!(e.contains("residual_settings.k_slip"), "{e}");
    let e = bad("pi", serde_json::json!({"ramp_time": -0.1}));
    assert!(
        e.contains("residual_settings.ramp_time") && e.contains("> 0"),
        "{e}"
    );
    let e = bad("ramp", serde_json::json!([1, 2]));
    assert!(e.contains("residual_settings"), "{e}");
    // Through the environment's config.
    let config = EnvConfig {
        action_mode: env_core::ActionMode::Residual,
        residual_settings: serde_json::json!({"ramp_time": 0.0}),
        ..EnvConfig::for_task(Task::Upshift)
    };
    let err = baselines::make_env(config, 1, 0).unwrap_err();
    assert!(matches!(err, Error::InvalidParams(_)), "{err}");
    assert!(
        err.to_string().contains("residual_settings.ramp_time"),
        "{err}"
    );
}

#[test]
fn settings_change_the_baseline() {
    let run = |settings: serde_json::Value| {
        let config = EnvConfig {
            threads: 1,
            residual_settings: settings,
            ..EnvConfig::for_task(Task::Upshift)
        };
        run_baseline(config, "backstepping", 1, 0).unwrap()[0]
    };
    let paper = run(serde_json::Value::Null);
    let fast = run(serde_json::json!({"approach_time": 0.08, "ramp_time": 0.2}));
    assert!(
        fast.metrics.engagement_time.unwrap() < paper.metrics.engagement_time.unwrap() - 0.05,
        "{:?} vs {:?}",
        fast.metrics.engagement_time,
        paper.metrics.engagement_time
    );
}
