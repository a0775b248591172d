//! The named tasks (docs/MODEL.md §6) driven by the backstepping baseline: an upshift with torque
//! management, a launch from standstill, and a clamp too fast for the launch.

use baselines::evaluation::run_baseline;
use baselines::make_env;
use env_core::params::Task;
use env_core::{ActionMode, AutoReset, EnvConfig, EpisodeSummary, Failure};

fn nominal(task: Task) -> EpisodeSummary {
    let s = run_baseline(EnvConfig::for_task(task), "backstepping", 1, 0).unwrap()[0];
    println!("{task:?}: {}", serde_json::to_string(&s).unwrap());
    s
}

#[test]
fn nominal_upshift_dissipates_1_to_3_kj_below_the_limiter() {
    let s = nominal(Task::Upshift);
    let m = s.metrics;
    assert!(s.success, "{s:?}");
    assert!(
        (1e3..=3e3).contains(&m.dissipated_energy),
        "{}",
        m.dissipated_energy
    );
    assert_eq!(m.time_above_limiter, 0.0);
}

#[test]
fn nominal_launch_engages_without_stall() {
    let s = nominal(Task::Launch);
    let m = s.metrics;
    assert!(s.success && s.failure.is_none(), "{s:?}");
    let t = m.engagement_time.unwrap();
    assert!((0.3..=1.0).contains(&t), "{t}");
    assert!(
        (5e3..=15e3).contains(&m.dissipated_energy),
        "{}",
        m.dissipated_energy
    );
    assert!(m.min_engine_speed > EnvConfig::for_task(Task::Launch).limits.idle_speed);
}

#[test]
fn clamping_at_once_stalls_the_engine_on_launch() {
    // Direct mode, minimum current from the start: the valve dumps and the plate clamps in a
    // few tens of milliseconds, far faster than the vehicle can take up the engine's speed.
    let mut cfg = EnvConfig::for_task(Task::Launch);
    cfg.action_mode = ActionMode::Direct;
    cfg.autoreset = AutoReset::Disabled;
    let mut env = make_env(cfg, 1, 0).unwrap();
    let summary = loop {
        env.step(&[-1.0]).unwrap();
        if let Some(s) = env.summaries().next().flatten() {
            break *s;
        }
    };
    println!(
        "too-fast clamp: {}",
        serde_json::to_string(&summary).unwrap()
    );
    assert_eq!(summary.failure, Some(Failure::Stall), "{summary:?}");
}

#[test]
fn default_settings_are_the_settings_structs_defaults_for_the_task() {
    use baselines::backstepping::BacksteppingConfig;
    let launch = baselines::default_settings("backstepping", Task::Launch).unwrap();
    assert_eq!(launch["approach_time"], 0.35);
    assert_eq!(launch["ramp_time"], 0.7);
    let upshift = baselines::default_settings("backstepping", Task::Upshift).unwrap();
    let parsed: BacksteppingConfig = serde_json::from_value(upshift).unwrap();
    assert_eq!(parsed, BacksteppingConfig::default());
    for name in baselines::BASELINES {
        assert!(baselines::default_settings(name, Task::Downshift)
            .unwrap()
            .is_object());
    }
    let err = baselines::default_settings("bang_bang", Task::Upshift).unwrap_err();
    assert!(
        err.to_string().contains("unknown baseline `bang_bang`"),
        "{err}"
    );
}
