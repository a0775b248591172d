//! A server process killed mid-episode: the client gets a clear error within its timeout
//! (the server is reported lost through its liveliness token); a restarted server serves
//! new sessions, to new clients and to the old one once Zenoh has reconnected.

use crate::common::*;
use serde_json::json;
use std::time::{Duration, Instant};
use zenoh_bridge::client::{client_config, Client};
use zenoh_bridge::ClientError;

#[test]
fn killed_server_is_reported_and_a_restarted_one_serves() {
    let port = free_port();
    let ep = endpoint(port);
    let args = ["--listen", &ep, "--name", "victim", "--log", "warn"];
    let mut server = ServerProcess::start(port, &args);
    let timeout = Duration::from_secs(3);
    let c = Client::new(client_config(&[&ep]), "clutch", timeout).unwrap();
    assert_eq!(
        c.wait_for_server(Duration::from_secs(10)).unwrap(),
        "victim"
    );
    let mut env = c.open("victim", 4, 1, json!({"threads": 1})).unwrap();
    env.reset(None, None).unwrap();
    for k in 0..20 {
        env.step(&actions(k, 4, 0)).unwrap();
    }
    server.kill();
    let start = Instant::now();
    let e = env.step(&actions(20, 4, 0)).unwrap_err();
    let took = start.elapsed();
    assert!(
        took <= timeout + Duration::from_millis(800),
        "error after {took:?}"
    );
    assert!(
        matches!(
            e,
            ClientError::ServerLost { .. }
                | ClientError::NoServer { .. }
                | ClientError::Timeout { .. }
        ),
        "{e}"
    );
    // Within the timeout the liveliness token's removal has arrived.
    let start = Instant::now();
    while !env.server_lost() && start.elapsed() < timeout {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(env.server_lost());
    let e = env.step(&actions(21, 4, 0)).unwrap_err();
    assert!(matches!(e, ClientError::ServerLost { .. }), "{e}");
    assert!(
        e.to_string().contains("victim") && e.to_string().contains("lost"),
        "{e}"
    );
    drop(env);

    let _server = ServerProcess::start(port, &args);
    let fresh = client(port);
    let mut env = fresh.open("victim", 2, 1, json!({})).unwrap();
    env.reset(None, None).unwrap();
    env.step(&[0.0, 0.0]).unwrap();
    env.close().unwrap();
    // The old client reconnects by itself (bounded wait).
    let start = Instant::now();
    let mut reopened = None;
    while start.elapsed() < Duration::from_secs(15) {
        match c.open("victim", 1, 0, json!({})) {
            Ok(e) => {
                reopened = Some(e);
                break;
            }
            Err(_) => std::thread::sleep(Duration::from_millis(200)),
        }
    }
    let mut env = reopened.expect("the old client reconnects to the restarted server");
    env.reset(None, None).unwrap();
    env.close().unwrap();
}

fn signal(pid: u32, sig: &str) {
    let ok = std::process::Command::new("kill")
        .args([sig, &pid.to_string()])
        .status()
        .expect("kill runs")
        .success();
    assert!(ok, "kill {sig} {pid}");
}

/// Whether every thread of process `pid` is stopped (state `T` in `/proc`).
fn all_threads_stopped(pid: u32) -> bool {
    let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) else {
        return false;
    };
    tasks.flatten().all(|t| {
        std::fs::read_to_string(t.path().join("stat")).is_ok_and(|st| {
            // The state follows the command name in parentheses.
            st.rsplit_once(") ")
                .is_some_and(|(_, rest)| rest.starts_with('T') || rest.starts_with('t'))
        })
    })
}

/// SIGSTOP, then waits (bounded) until the kernel has stopped every thread: a thread that
/// was running on another core when the signal was sent could otherwise still answer.
fn freeze(pid: u32) {
    signal(pid, "-STOP");
    let start = Instant::now();
    while !all_threads_stopped(pid) {
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "{pid} does not stop"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// A frozen server (SIGSTOP): a client with the `timeout`, its session of 3 envs reset, and
/// the local twin.
fn frozen_session(
    name: &str,
    timeout: Duration,
) -> (
    ServerProcess,
    Client,
    zenoh_bridge::RemoteEnv,
    env_core::VecEnv,
) {
    let port = free_port();
    let ep = endpoint(port);
    let server = ServerProcess::start(port, &["--listen", &ep, "--name", name, "--log", "warn"]);
    let c = Client::new(client_config(&[&ep]), "clutch", timeout).unwrap();
    c.wait_for_server(Duration::from_secs(20)).unwrap();
    let cfg = json!({"threads": 1, "time_limit": 0.05});
    let mut env = c.open(name, 3, 2, cfg.clone()).unwrap();
    let mut local = local(&cfg, 3, 2);
    env.reset(None, None).unwrap();
    local.reset(None, None).unwrap();
    (server, c, env, local)
}

#[test]
fn a_frozen_server_times_out_and_the_same_request_can_be_retried() {
    let timeout = Duration::from_secs(1);
    let (server, _c, mut env, mut local) = frozen_session("frozen", timeout);
    let pid = server.0.id();
    freeze(pid);
    let start = Instant::now();
    let e = env.step(&actions(0, 3, 0)).unwrap_err();
    let took = start.elapsed();
    signal(pid, "-CONT");
    assert!(matches!(e, ClientError::Timeout { .. }), "{e}");
    // At least the timeout; the upper margin is wide for a loaded machine.
    assert!(
        took >= Duration::from_millis(900) && took <= timeout + Duration::from_secs(4),
        "{took:?}"
    );
    // The same step again (same request id): executed once, whichever copy arrived first.
    for k in 0..60 {
        let a = actions(k, 3, 0);
        let r = env.step(&a).unwrap();
        local.step(&a).unwrap();
        assert_same_step(&r, &local, &format!("step {k} after the timeout"));
    }
}

#[test]
fn a_timed_out_step_followed_by_a_different_step_returns_the_new_steps_result() {
    let timeout = Duration::from_secs(1);
    let (server, _c, mut env, mut local) = frozen_session("frozen2", timeout);
    let pid = server.0.id();
    let a1 = vec![1.0f32; 3];
    let a2 = vec![-1.0f32; 3];
    freeze(pid);
    let e = env.step(&a1).unwrap_err();
    signal(pid, "-CONT");
    assert!(matches!(e, ClientError::Timeout { .. }), "{e}");
    // A different step is a new request with a new id: the server runs the first step when
    // it thaws (it had received it), then this one, and this one's result comes back.
    let r = env.step(&a2).unwrap();
    local.step(&a1).unwrap();
    let after_a1 = local.observations().to_vec();
    local.step(&a2).unwrap();
    assert_same_step(&r, &local, "the new step after a timed-out one");
    assert_ne!(r.obs, after_a1, "not the timed-out step's result");
    // And the session goes on: a reset is in sequence (no `out_of_order`).
    env.reset(None, None).unwrap();
}
