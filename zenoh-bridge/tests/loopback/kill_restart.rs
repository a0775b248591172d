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

#[test]
fn a_frozen_server_times_out_and_the_same_request_can_be_retried() {
    let port = free_port();
    let ep = endpoint(port);
    let server = ServerProcess::start(
        port,
        &["--listen", &ep, "--name", "frozen", "--log", "warn"],
    );
    let timeout = Duration::from_secs(1);
    let c = Client::new(client_config(&[&ep]), "clutch", timeout).unwrap();
    c.wait_for_server(Duration::from_secs(10)).unwrap();
    let cfg = json!({"threads": 1, "time_limit": 0.05});
    let mut env = c.open("frozen", 3, 2, cfg.clone()).unwrap();
    let mut local = local(&cfg, 3, 2);
    env.reset(None, None).unwrap();
    local.reset(None, None).unwrap();
    let pid = server.0.id();
    signal(pid, "-STOP");
    let start = Instant::now();
    let e = env.step(&actions(0, 3, 0)).unwrap_err();
    let took = start.elapsed();
    signal(pid, "-CONT");
    assert!(matches!(e, ClientError::Timeout { .. }), "{e}");
    assert!(
        took >= Duration::from_millis(900) && took <= Duration::from_millis(2500),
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
