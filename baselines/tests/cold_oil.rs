//! Cold oil (docs/MODEL.md §6, "Oil temperature"): the same backstepping controller, built on
//! the nominal 40 °C plant, engages a −20 °C plant (Walther viscosity ≈ 20×, stiffer oil)
//! measurably slower (by ≥ 5 control periods): the thick oil's laminar resistance in the line
//! (20× at −20 °C) slows the chamber's emptying while the plate is brought back to the lining.
//! The closed loop makes up most of it, so the difference is small (≈ 2 %).

use baselines::evaluation::run_baseline;
use env_core::params::Task;
use env_core::{EnvConfig, EpisodeSummary};

/// The backstepping baseline of `task`'s nominal configuration on the plant at `temperature`.
fn engage(task: Task, temperature: f64) -> EpisodeSummary {
    let mut cfg = EnvConfig::for_task(task);
    let mut plant = cfg.params.clone();
    plant.fluid.temperature = temperature;
    cfg.fixed_plants = vec![plant];
    let s = run_baseline(cfg, "backstepping", 1, 0).unwrap()[0];
    println!(
        "{task:?} at {temperature} °C: success {}, engagement {:?} s, {:.0} J, peak jerk {:.1} m/s³",
        s.success, s.metrics.engagement_time, s.metrics.dissipated_energy, s.metrics.peak_jerk
    );
    s
}

#[test]
fn cold_oil_engages_slower() {
    // Measured: engagement 0.512 → 0.522 s (10.5 → 10.8 kJ), upshift 0.345 → 0.351 s.
    for task in [Task::Engagement, Task::Upshift] {
        let warm = engage(task, 40.0);
        let cold = engage(task, -20.0);
        let t_warm = warm.metrics.engagement_time.expect("warm plant locked");
        let t_cold = cold.metrics.engagement_time.expect("cold plant locked");
        assert!(
            t_cold >= t_warm + 0.005,
            "{task:?}: cold {t_cold} s vs warm {t_warm} s"
        );
    }
}
