//! Files of the previous layout load unchanged: an upshift snapshot (three randomised plants,
//! 40 steps in) and the four task presets written by the build of commit aeb490e, before the
//! parameters moved beside their parts. The snapshot restores, re-serialises to the same content
//! and continues as it did in that build (the hash of its next 200 steps was printed there).

use env_core::params::Task;
use env_core::{EnvSnapshot, Params, VecEnv};

const SNAPSHOT: &str = include_str!("fixtures/upshift_snapshot_aeb490e.json");
const PRESETS: &str = include_str!("fixtures/task_params_aeb490e.json");

fn fnv(hash: &mut u64, x: f64) {
    for b in x.to_bits().to_le_bytes() {
        *hash ^= u64::from(b);
        *hash = hash.wrapping_mul(0x100_0000_01b3);
    }
}

#[test]
fn a_snapshot_of_the_previous_layout_restores_and_continues_bit_for_bit() {
    let snap = EnvSnapshot::from_json(SNAPSHOT).unwrap();
    // It re-serialises to the same content, but for the options added since, at their
    // defaults (compared as JSON values: the text's key order is the structs').
    let mut again: serde_json::Value = serde_json::from_str(&snap.to_json()).unwrap();
    let config = again["config"].as_object_mut().unwrap();
    for (added, default) in [
        ("observation_scale", serde_json::json!("engineering")),
        ("credit", serde_json::json!("known")),
        ("action_bound", serde_json::json!(1.0)),
    ] {
        assert_eq!(config.remove(added), Some(default), "{added}");
    }
    let before: serde_json::Value = serde_json::from_str(SNAPSHOT).unwrap();
    assert_eq!(again, before, "the layout changed");
    let mut env = VecEnv::new(snap.config.clone(), snap.num_envs(), 0, None).unwrap();
    env.restore(&snap).unwrap();
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for k in 0..200 {
        let a = [0.1 + 0.002 * k as f32, -0.4, 0.2];
        env.step(&a).unwrap();
        for &o in env.observations() {
            fnv(&mut h, o as f64);
        }
        for r in env.rewards() {
            fnv(&mut h, r);
        }
    }
    assert_eq!(format!("{h:016x}"), "4007a8c357062144");
}

#[test]
fn the_task_presets_of_the_previous_layout_load_and_serialise_alike() {
    let files: Vec<serde_json::Value> = serde_json::from_str(PRESETS).unwrap();
    let tasks = [
        Task::Engagement,
        Task::Upshift,
        Task::Downshift,
        Task::Launch,
    ];
    assert_eq!(files.len(), tasks.len());
    for (file, task) in files.into_iter().zip(tasks) {
        let text = file.to_string();
        let loaded = Params::from_str_as(&text, env_core::params::Format::Json).unwrap();
        assert_eq!(loaded, Params::for_task(task), "{task:?}");
        assert_eq!(serde_json::to_value(&loaded).unwrap(), file, "{task:?}");
    }
}
