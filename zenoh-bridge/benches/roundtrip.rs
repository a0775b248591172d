//! Step round trip over Zenoh vs a bare Zenoh get/reply of the same payload sizes, measured
//! in the same run, and steps/s with one and two servers (BENCHMARKS.md at the root).
//!
//! `cargo bench -p zenoh-bridge --bench roundtrip` (full run, a few minutes on 2 cores);
//! without `--bench` (as `cargo test --all-targets` runs it) a short smoke run.
//!
//! Everything runs on loopback TCP in this process: each server and the client have their
//! own Zenoh session (server peers listen on 127.0.0.1, the client connects in client mode),
//! so every request crosses the TCP stack as it would between processes.
//!
//! Two references per batch size: the bare get/reply (a queryable answering a prepared
//! payload at once), and the bare get/reply whose queryable first steps its own copy of the
//! same env (the same physics in the same place, competing for the same 2 cores with the
//! Zenoh threads): the remote step over the latter is the bridge's whole overhead.

use env_core::{EnvConfig, VecEnv};
use std::sync::Mutex;
use std::time::{Duration, Instant};
use zenoh::Wait;
use zenoh_bridge::client::{client_config, Client, ShardedEnv};
use zenoh_bridge::{protocol, Server, ServerOptions};

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("bind")
        .port()
}

fn server(port: u16, name: &str) -> Server {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"peer\"").unwrap();
    c.insert_json5("listen/endpoints", &format!("[\"tcp/127.0.0.1:{port}\"]"))
        .unwrap();
    c.insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    Server::start(
        c,
        ServerOptions {
            name: Some(name.into()),
            ..ServerOptions::default()
        },
    )
    .expect("server")
}

fn client(port: u16) -> Client {
    let ep = format!("tcp/127.0.0.1:{port}");
    let c = Client::new(client_config(&[&ep]), "clutch", Duration::from_secs(10)).unwrap();
    c.wait_for_server(Duration::from_secs(10)).unwrap();
    c
}

/// A local env of `n` envs as the server builds it (seed 1).
fn local_env(config: &serde_json::Value, n: usize) -> VecEnv {
    baselines::make_env(EnvConfig::from_json(&config.to_string()).unwrap(), n, 1).unwrap()
}

/// Median and 99th percentile [µs].
fn stats(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    (at(0.5), at(0.99))
}

fn us(d: Duration) -> f64 {
    d.as_secs_f64() * 1e6
}

fn main() {
    let full = std::env::args().any(|a| a == "--bench");
    // One stepping thread: the compute is the same on both sides and does not fight the
    // client and the Zenoh threads for the 2 cores.
    let config = serde_json::json!({ "time_limit": 1.5, "threads": 1 });
    let sizes = [1usize, 64, 1024];
    let iters = |n: usize| match (full, n) {
        (false, _) => 30,
        (true, 1) => 5000,
        (true, 64) => 3000,
        _ => 1000,
    };
    println!(
        "cores: {}",
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    println!("\n## Round trip per request [µs] (median / p99)\n");
    println!("| envs per request | request / reply bytes | remote step | bare get/reply | step ÷ bare (median) | local `VecEnv::step` | server's `VecEnv::step` (mean) | remote − local step (median of pairs) | (remote − local) ÷ bare | bare get/reply + the same step in the queryable | step ÷ (bare + step) (median) |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let port = free_port();
    let srv = server(port, "bench");
    let c = client(port);
    for &n in &sizes {
        let k = iters(n);
        let mut env = c.open("bench", n, 1, config.clone()).unwrap();
        env.reset(None, None).unwrap();
        let actions = vec![0.0f32; n];
        // The sizes of this request and its reply, for the bare echo.
        let request_len = protocol::encode_step(0, &actions).len();
        let reply_len = {
            let mut e = local_env(&config, n);
            e.step(&actions).unwrap();
            protocol::encode_step_reply(0, &e.outputs()).len()
        };
        let reply = vec![7u8; reply_len];
        let key = format!("bench/bare/{n}");
        let _bare = srv
            .zenoh_session()
            .declare_queryable(&key)
            .callback(move |q| {
                let _ = q.reply(q.key_expr().clone(), reply.clone()).wait();
            })
            .wait()
            .unwrap();
        // The same, with the queryable stepping its own copy of the env before it answers.
        let worker = Mutex::new(local_env(&config, n));
        worker.lock().unwrap().reset(None, None).unwrap();
        let reply_work = vec![7u8; reply_len];
        let actions_work = actions.clone();
        let key_work = format!("bench/bare_work/{n}");
        let _bare_work = srv
            .zenoh_session()
            .declare_queryable(&key_work)
            .callback(move |q| {
                worker.lock().unwrap().step(&actions_work).unwrap();
                let _ = q.reply(q.key_expr().clone(), reply_work.clone()).wait();
            })
            .wait()
            .unwrap();
        let request = vec![3u8; request_len];
        // The same step computed locally (what the server spends per request), interleaved
        // with the two round trips so that all three see the same machine load.
        let mut local = local_env(&config, n);
        let info0 = c.info("bench").unwrap();
        let mut step_t = Vec::with_capacity(k);
        let mut bare_t = Vec::with_capacity(k);
        let mut local_t = Vec::with_capacity(k);
        let mut overhead_t = Vec::with_capacity(k);
        let mut work_t = Vec::with_capacity(k);
        local.reset(None, None).unwrap(); // as the remote env was
        for i in 0..(k + k / 10) {
            let t = Instant::now();
            env.step(&actions).unwrap();
            let s = us(t.elapsed());
            let t = Instant::now();
            let got = c.request(&key, request.clone()).unwrap().0;
            let b = us(t.elapsed());
            assert_eq!(got.len(), reply_len);
            let t = Instant::now();
            local.step(&actions).unwrap();
            let l = us(t.elapsed());
            let t = Instant::now();
            c.request(&key_work, request.clone()).unwrap();
            let w = us(t.elapsed());
            if i >= k / 10 {
                work_t.push(w);
                step_t.push(s);
                bare_t.push(b);
                local_t.push(l);
                // The two steps do the same work (same seed, same actions).
                overhead_t.push(s - l);
            }
        }
        let info1 = c.info("bench").unwrap();
        let server_steps = info1["steps"].as_f64().unwrap() - info0["steps"].as_f64().unwrap();
        let server_us = 1e6
            * (info1["stepping_seconds"].as_f64().unwrap()
                - info0["stepping_seconds"].as_f64().unwrap())
            / server_steps;
        let (sm, sp) = stats(step_t);
        let (bm, bp) = stats(bare_t);
        let (lm, lp) = stats(local_t);
        let (om, _) = stats(overhead_t);
        let (wm, wp) = stats(work_t);
        println!(
            "| {n} | {request_len} / {reply_len} | {sm:.0} / {sp:.0} | {bm:.0} / {bp:.0} | {:.2} | {lm:.0} / {lp:.0} | {server_us:.0} | {om:.0} | {:.2} | {wm:.0} / {wp:.0} | {:.2} |",
            sm / bm,
            om / bm,
            sm / wm
        );
        env.close().unwrap();
    }
    drop(c);
    drop(srv);

    println!("\n## Throughput: env steps/s, 1024 envs per vector step\n");
    println!("| servers | stepping threads per session | vector steps/s | env steps/s |");
    println!("|---|---|---|---|");
    let n = 1024;
    let (p1, p2) = (free_port(), free_port());
    let s1 = server(p1, "tp-a");
    let s2 = server(p2, "tp-b");
    let (c1, c2) = (client(p1), client(p2));
    let duration = Duration::from_secs_f64(if full { 10.0 } else { 0.3 });
    let one = vec![(&c1, "tp-a")];
    let two = vec![(&c1, "tp-a"), (&c2, "tp-b")];
    for (servers, threads) in [(&one, 1), (&two, 1), (&one, 0)] {
        let cfg = serde_json::json!({ "time_limit": 1.5, "threads": threads });
        let mut env = ShardedEnv::open(servers, n, 1, cfg).unwrap();
        env.reset(None, None).unwrap();
        let actions = vec![0.0f32; n];
        for _ in 0..20 {
            env.step(&actions).unwrap();
        }
        let t = Instant::now();
        let mut steps = 0u64;
        while t.elapsed() < duration && steps < 1_000_000 {
            env.step(&actions).unwrap();
            steps += 1;
        }
        let rate = steps as f64 / t.elapsed().as_secs_f64();
        let threads = if threads == 0 {
            "one per core".to_string()
        } else {
            threads.to_string()
        };
        println!(
            "| {} | {threads} | {rate:.0} | {:.3e} |",
            servers.len(),
            rate * n as f64
        );
        env.close().unwrap();
    }
    drop((s1, s2));
}
