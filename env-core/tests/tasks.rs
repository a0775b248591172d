//! Task presets: selected by one option (also from JSON), validated, and the limiter metric.

use env_core::params::{EngineModel, Task};
use env_core::{ActionMode, AutoReset, EnvConfig, VecEnv};

#[test]
fn json_task_option_selects_the_preset_and_keeps_overrides() {
    let c = EnvConfig::from_json(
        r#"{"task": "launch", "time_limit": 3.0, "params": {"scenario": {"demand": 0.4}}}"#,
    )
    .unwrap();
    let mut expected = EnvConfig::for_task(Task::Launch);
    expected.time_limit = 3.0;
    expected.params.scenario.demand = 0.4;
    assert_eq!(c, expected);
    c.validate().unwrap();
    assert_eq!(c.params.engine.model, EngineModel::Map);
    // Without a task: today's defaults.
    assert_eq!(EnvConfig::from_json("{}").unwrap(), EnvConfig::default());
    let e = EnvConfig::from_json(r#"{"task": "wheelie"}"#)
        .unwrap_err()
        .to_string();
    assert!(e.contains("task") && e.contains("launch"), "{e}");
}

#[test]
fn task_and_params_must_agree() {
    let c = EnvConfig {
        task: Task::Upshift,
        ..Default::default()
    };
    let e = c.validate().unwrap_err().to_string();
    assert!(e.contains("task") && e.contains("engagement"), "{e}");
    for task in [
        Task::Engagement,
        Task::Upshift,
        Task::Downshift,
        Task::Launch,
    ] {
        EnvConfig::for_task(task).validate().unwrap();
    }
}

#[test]
fn full_observation_adds_the_engine_only_when_enabled() {
    let mut c = EnvConfig::for_task(Task::Upshift);
    c.observation = env_core::spec::ObservationSet::Full;
    let names: Vec<String> = c
        .observation_signals()
        .into_iter()
        .map(|s| s.name)
        .collect();
    // 25 core entries (with the two lining temperatures), 12 line modes, 8 engine entries.
    assert_eq!(names.len(), 25 + 12 + 8);
    assert_eq!(&names[37..39], ["T_e", "T_req"]);
    c = EnvConfig {
        observation: env_core::spec::ObservationSet::Full,
        ..Default::default()
    };
    assert_eq!(c.observation_signals().len(), 25 + 12);
}

#[test]
fn an_open_clutch_at_full_demand_sits_on_the_limiter_and_is_recorded() {
    let mut c = EnvConfig::for_task(Task::Upshift);
    c.params.tcu.intervention = false;
    c.params.scenario.demand = 1.0;
    c.action_mode = ActionMode::Direct;
    c.autoreset = AutoReset::Disabled;
    let mut env = VecEnv::new(c, 1, 0, None).unwrap();
    let mut peak: f64 = 0.0;
    let summary = loop {
        env.step(&[1.0]).unwrap(); // full current: the clutch stays open
        peak = peak.max(env.batch().state(0).omega_e);
        if let Some(s) = env.summaries().next().flatten() {
            break *s;
        }
    };
    let m = summary.metrics;
    println!(
        "limiter: peak {peak:.1} rad/s, {:.3} s above it of {:.2} s",
        m.time_above_limiter, m.duration
    );
    assert!(peak <= 681.0, "{peak}");
    assert!(m.time_above_limiter > 0.0 && m.time_above_limiter < 0.1 * m.duration);
}

#[test]
fn coordinated_action_commands_current_and_engine_torque() {
    let mut c = EnvConfig::for_task(Task::Upshift);
    c.action_mode = ActionMode::Coordinated;
    let mut env = VecEnv::new(c.clone(), 2, 0, None).unwrap();
    let names: Vec<&str> = env
        .action_signals()
        .iter()
        .map(|s| s.name.as_str())
        .collect();
    assert_eq!(names, ["i_c", "pedal"]);
    let e = env.step(&[1.0, 0.0]).unwrap_err().to_string();
    assert!(
        e.contains("actions") && e.contains("2 action entries"),
        "{e}"
    );
    // Clutch held open (full current); env 0 at full throttle, env 1 closed throttle.
    for _ in 0..100 {
        env.step(&[1.0, 1.0, 1.0, -1.0]).unwrap();
    }
    let (up, down) = (env.batch().state(0), env.batch().state(1));
    let start = c.params.initial_speeds().0;
    assert!(up.omega_e > start + 10.0, "{}", up.omega_e);
    assert!(down.omega_e < start - 2.0, "{}", down.omega_e);
    assert!((down.t_e + env.batch().model(1).engine().drag(down.omega_e)).abs() < 1.0);
    // The held engine has no torque to command.
    let bad = EnvConfig {
        action_mode: ActionMode::Coordinated,
        ..Default::default()
    };
    let e = bad.validate().unwrap_err().to_string();
    assert!(e.contains("action_mode") && e.contains("map engine"), "{e}");
}
