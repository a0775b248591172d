//! Soak: many open/reset/step/close cycles against one server process, whose resident memory
//! must stay flat (a leak per cycle would show as a slope).

use crate::common::*;
use serde_json::json;
use std::time::Duration;
use zenoh_bridge::client::{client_config, Client};

/// Least-squares slope of `ys` against their index.
fn slope(ys: &[f64]) -> f64 {
    let n = ys.len() as f64;
    let mx = (n - 1.0) / 2.0;
    let my = ys.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (i, y) in ys.iter().enumerate() {
        let dx = i as f64 - mx;
        sxy += dx * (y - my);
        sxx += dx * dx;
    }
    sxy / sxx
}

#[test]
fn open_step_close_cycles_keep_the_server_memory_flat() {
    // A client that opens 4 sessions of 64 envs, resets and steps them and closes them, 300
    // times: 1200 sessions, the session churn of an hour of a client that opens one every 3 s,
    // at a bounded count (small sessions: what leaks per session, not per env, shows).
    const CYCLES: usize = 300;
    const WARMUP: usize = 100;
    let (sessions, n, steps) = (4, 64, 5);
    let port = free_port();
    let ep = endpoint(port);
    let server = ServerProcess::start(port, &["--listen", &ep, "--name", "soak", "--log", "warn"]);
    let pid = server.0.id();
    let c = Client::new(client_config(&[&ep]), "clutch", Duration::from_secs(60)).unwrap();
    c.wait_for_server(Duration::from_secs(20)).unwrap();
    let config = json!({"time_limit": 0.05, "threads": 1});
    let zeros = vec![0.25f32; n];
    let mut rss = Vec::with_capacity(CYCLES);
    for cycle in 0..CYCLES {
        let mut envs: Vec<_> = (0..sessions)
            .map(|k| {
                c.open("soak", n, (cycle * sessions + k) as u64, config.clone())
                    .unwrap()
            })
            .collect();
        for e in &mut envs {
            e.reset(None, None).unwrap();
        }
        for _ in 0..steps {
            // Every session's step in flight at once, as a sharded client sends them.
            let pending: Vec<_> = envs
                .iter_mut()
                .map(|e| e.begin_step(&zeros).unwrap())
                .collect();
            for (e, p) in envs.iter_mut().zip(pending) {
                e.finish_step(p).unwrap();
            }
        }
        for e in envs {
            e.close().unwrap();
        }
        rss.push(status_bytes(pid, "VmRSS") as f64);
    }
    let samples: Vec<String> = rss
        .iter()
        .step_by(25)
        .map(|b| format!("{:.1}", b / 1048576.0))
        .collect();
    println!("soak: RSS every 25 cycles [MiB]: {}", samples.join(" "));
    let info = c.info("soak").unwrap();
    assert_eq!(info["sessions"], 0, "every session closed");
    let tail = &rss[WARMUP..];
    let per_cycle = slope(tail);
    let (lo, hi) = tail
        .iter()
        .fold((f64::MAX, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
    println!(
        "soak: {CYCLES} cycles of {sessions} × {n} envs × {steps} steps; RSS {:.1} MiB after \
         warm-up, {:.1}..{:.1} MiB after, slope {per_cycle:.0} bytes/cycle",
        rss[WARMUP - 1] / 1048576.0,
        lo / 1048576.0,
        hi / 1048576.0,
    );
    // 16 KiB/cycle = 3.2 MiB over the measured cycles: a leak of a session's thread stack
    // pages, its env or its replies per cycle would exceed it.
    assert!(per_cycle < 16384.0, "RSS grows {per_cycle:.0} bytes/cycle");
}
