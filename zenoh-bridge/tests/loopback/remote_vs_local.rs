//! A remote session and a local env with the same options and seed give bit-identical
//! trajectories (observations, rewards, flags, final observations, summaries, baseline
//! currents), through autoresets, in direct and residual mode; snapshot/restore over the wire
//! resumes exactly; the spec matches the local env; the step reply's reset-in-step mask is the
//! local env's.

use crate::common::*;
use serde_json::json;
use zenoh_bridge::protocol::{self, MsgType, STEP_HAS_RESET_IN_STEP};
use zenoh_bridge::ServerOptions;

fn run(config: serde_json::Value, n: usize, seed: u64, steps: usize) {
    let port = free_port();
    let server = start_server(port, "ref", ServerOptions::default());
    let client = client(port);
    let mut remote = client.open("ref", n, seed, config.clone()).unwrap();
    let mut env = local(&config, n, seed);
    let obs = remote.reset(Some(seed + 1), None).unwrap();
    env.reset(Some(seed + 1), None).unwrap();
    assert_eq!(obs, env.observations(), "reset obs");
    let dim = env.action_signals().len();
    assert_eq!(remote.action_dim(), dim);
    let mut ended = 0;
    for k in 0..steps {
        let a = actions(k, n * dim, 0);
        let r = remote.step(&a).unwrap();
        env.step(&a).unwrap();
        assert_same_step(&r, &env, &format!("step {k}"));
        ended += r
            .terminated
            .iter()
            .chain(&r.truncated)
            .filter(|&&b| b)
            .count();
        if k == steps / 3 {
            // Masked reset with a new seed, on both.
            let mask: Vec<bool> = (0..n).map(|i| i % 2 == 0).collect();
            let o = remote.reset(Some(77), Some(&mask)).unwrap();
            env.reset(Some(77), Some(&mask)).unwrap();
            assert_eq!(o, env.observations(), "masked reset obs");
        }
    }
    assert!(ended > 0, "the run covers episode ends");
    remote.close().unwrap();
    assert_eq!(server.session_count(), 0);
}

#[test]
fn direct_mode_same_step_autoreset_with_noise_and_randomisation() {
    let config = json!({
        "time_limit": 0.08,
        "autoreset": "same_step",
        "randomization": {"engine_torque": [40.0, 120.0], "friction_scale": [0.8, 1.2]},
        "sensors": {"position_noise": 2e-5, "pressure_noise": 2e3, "delay": 1},
        "threads": 1,
    });
    run(config, 7, 5, 200);
}

#[test]
fn residual_mode_next_step_autoreset() {
    let config = json!({
        "time_limit": 0.06,
        "action_mode": "residual",
        "residual_controller": "pi",
        "threads": 2,
    });
    run(config, 33, 9, 150);
}

#[test]
fn coordinated_mode_two_action_entries_per_env() {
    // Current and engine torque request per env, with autoresets.
    let config = json!({
        "task": "upshift",
        "action_mode": "coordinated",
        "time_limit": 0.06,
        "randomization": {"engine_torque": [40.0, 120.0]},
        "threads": 1,
    });
    run(config, 5, 11, 120);
}

#[test]
fn a_step_with_the_wrong_action_entries_is_a_named_error() {
    let port = free_port();
    let _server = start_server(port, "coord", ServerOptions::default());
    let c = client(port);
    let config = json!({"task": "upshift", "action_mode": "coordinated", "threads": 1});
    let n = 3;
    let mut remote = c.open("coord", n, 2, config.clone()).unwrap();
    let mut env = local(&config, n, 2);
    assert_eq!(remote.action_dim(), 2);
    assert_eq!(remote.spec()["action"]["shape"], json!([2]));
    remote.reset(None, None).unwrap();
    env.reset(None, None).unwrap();
    // The client refuses a wrong count before sending.
    let e = remote.step(&[0.0; 3]).unwrap_err().to_string();
    assert!(e.contains("actions") && e.contains("3 envs × 2"), "{e}");
    // The server refuses what the header splits otherwise: 6 envs × 1, 2 × 2, 3 × 1.
    let key = remote.key(MsgType::Step);
    let id = remote.next_request_id();
    for (k, bytes) in [
        protocol::encode_step(id, &[0.0; 6]),
        protocol::encode_step_entries(id + 1, 2, &[0.0; 4]),
        protocol::encode_step(id + 2, &[0.0; 3]),
    ]
    .into_iter()
    .enumerate()
    {
        let reply = remote.send_raw(&key, bytes).unwrap();
        let f = protocol::decode_frame(&reply, usize::MAX).unwrap();
        let e = protocol::reply_error(&f).expect("an error reply");
        assert_eq!(e.code, protocol::ErrorCode::InvalidArgument, "case {k}");
        assert!(e.message.contains("actions"), "case {k}: {}", e.message);
    }
    // Nothing stepped: the next step equals the local env's first.
    let a = [0.5, 1.0, -0.2, -1.0, 1.0, 0.3];
    // (The raw requests used ids up to id + 2.)
    let bytes = remote
        .send_raw(&key, protocol::encode_step_entries(id + 3, 2, &a))
        .unwrap();
    let f = protocol::decode_reply(&bytes, MsgType::StepOk, id + 3).unwrap();
    env.step(&a).unwrap();
    assert_same_step(
        &protocol::StepReply::decode(&f).unwrap(),
        &env,
        "after the errors",
    );
}

#[test]
fn snapshot_restore_over_the_wire_resumes_exactly() {
    let port = free_port();
    let _server = start_server(port, "snap", ServerOptions::default());
    let client = client(port);
    let config = json!({"time_limit": 0.05, "action_mode": "residual", "threads": 1});
    let n = 4;
    let mut remote = client.open("snap", n, 3, config.clone()).unwrap();
    remote.reset(None, None).unwrap();
    for k in 0..30 {
        remote.step(&actions(k, n, 1)).unwrap();
    }
    let snap = remote.snapshot().unwrap();
    let first: Vec<_> = (30..90)
        .map(|k| remote.step(&actions(k, n, 1)).unwrap())
        .collect();
    let obs = remote.restore(&snap).unwrap();
    assert_eq!(obs.len(), n * remote.obs_dim());
    let again: Vec<_> = (30..90)
        .map(|k| remote.step(&actions(k, n, 1)).unwrap())
        .collect();
    assert_same_run(&first, &again, "restored in place");
    // Into another session of the same options.
    let mut other = client.open("snap", n, 999, config).unwrap();
    other.restore(&snap).unwrap();
    let third: Vec<_> = (30..90)
        .map(|k| other.step(&actions(k, n, 1)).unwrap())
        .collect();
    assert_same_run(&first, &third, "restored into another session");
}

#[test]
fn spec_matches_the_local_env() {
    let port = free_port();
    let _server = start_server(port, "spec", ServerOptions::default());
    let client = client(port);
    let config = json!({"observation": "full", "time_limit": 0.5});
    let mut remote = client.open("spec", 2, 1, config.clone()).unwrap();
    let env = local(&config, 2, 1);
    let spec = remote.fetch_spec().unwrap();
    assert_eq!(&spec, remote.spec());
    assert_eq!(spec["protocol_version"], protocol::VERSION);
    assert_eq!(spec["obs_dim"], env.obs_dim());
    assert_eq!(spec["num_envs"], 2);
    let low: Vec<f64> = env.signals().iter().map(|s| s.low).collect();
    assert_eq!(spec["observation"]["low"], json!(low));
    assert_eq!(spec["config"], serde_json::to_value(env.config()).unwrap());
    let action = env.action_signals();
    assert_eq!(spec["action"]["shape"], json!([action.len()]));
    assert_eq!(spec["action"]["signals"], json!(action));
    let low: Vec<f64> = action.iter().map(|s| s.low).collect();
    assert_eq!(spec["action"]["low"], json!(low));
    let high: Vec<f64> = action.iter().map(|s| s.high).collect();
    assert_eq!(spec["action"]["high"], json!(high));
    let info = client.info("spec").unwrap();
    assert_eq!(info["sessions"], 1);
    assert_eq!(info["protocol_version"], protocol::VERSION);
}

#[test]
fn reset_in_step_mask_is_the_local_envs() {
    let port = free_port();
    let _server = start_server(port, "autoreset", ServerOptions::default());
    let c = client(port);
    // `next_step` autoreset: an env whose episode ended is reset by the next step instead of
    // stepping; short episodes of different lengths (randomised engine torque).
    let config = json!({
        "time_limit": 0.03,
        "autoreset": "next_step",
        "randomization": {"engine_torque": [40.0, 120.0]},
        "threads": 1,
    });
    let n = 5;
    let mut remote = c.open("autoreset", n, 4, config.clone()).unwrap();
    let mut env = local(&config, n, 4);
    remote.reset(None, None).unwrap();
    env.reset(None, None).unwrap();
    // Raw requests, to see the flag: set exactly when some env was reset in the step.
    let key = remote.key(MsgType::Step);
    let first_id = remote.next_request_id();
    let (mut with_mask, mut without) = (0, 0);
    for k in 0..120 {
        let a = actions(k, n, 5);
        let id = first_id + k as u64;
        let bytes = remote
            .send_raw(&key, protocol::encode_step(id, &a))
            .unwrap();
        env.step(&a).unwrap();
        let f = protocol::decode_reply(&bytes, MsgType::StepOk, id).unwrap();
        let r = protocol::StepReply::decode(&f).unwrap();
        let local_mask = env.outputs().reset_in_step;
        assert_eq!(r.reset_in_step, local_mask, "step {k}: reset in step");
        let flagged = f.header.flags & STEP_HAS_RESET_IN_STEP != 0;
        assert_eq!(flagged, local_mask.contains(&true), "step {k}: flag");
        if flagged {
            with_mask += 1;
        } else {
            without += 1;
        }
        assert_same_step(&r, &env, &format!("step {k}"));
    }
    assert!(with_mask > 0 && without > 0, "{with_mask} / {without}");
}
