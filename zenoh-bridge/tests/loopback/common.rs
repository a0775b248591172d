//! Helpers of the integration tests: servers and clients on loopback TCP, distinct ports,
//! a local reference env, bitwise trajectory comparison.

use env_core::{EnvConfig, VecEnv};
use std::time::Duration;
use zenoh_bridge::client::{client_config, Client};
use zenoh_bridge::{RemoteEnv, Server, ServerOptions, StepReply};

/// A port free on 127.0.0.1 right now (the OS picks it).
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("bind 127.0.0.1:0")
        .port()
}

/// `tcp/127.0.0.1:<port>`.
pub fn endpoint(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

/// The Zenoh config of a server peer listening on `port` only.
pub fn server_config(port: u16) -> zenoh::Config {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"peer\"").unwrap();
    c.insert_json5("listen/endpoints", &format!("[\"{}\"]", endpoint(port)))
        .unwrap();
    c.insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    c
}

/// An in-process server named `name` on `port`.
pub fn start_server(port: u16, name: &str, options: ServerOptions) -> Server {
    Server::start(
        server_config(port),
        ServerOptions {
            name: Some(name.into()),
            ..options
        },
    )
    .expect("server starts")
}

/// A client of the server on `port`, waiting (bounded) until the server is visible.
pub fn client(port: u16) -> Client {
    let ep = endpoint(port);
    let c = Client::new(client_config(&[&ep]), "clutch", Duration::from_secs(5)).expect("client");
    c.wait_for_server(Duration::from_secs(10))
        .expect("server visible");
    c
}

/// An attacker's Zenoh session: a client of the server on `port` like any agent.
pub fn attacker(port: u16) -> zenoh::Session {
    use zenoh::Wait;
    zenoh::open(client_config(&[&endpoint(port)]))
        .wait()
        .unwrap()
}

/// Polls `done` every 10 ms until it holds; panics after `within` (a hang guard, not a
/// timing assertion).
pub fn wait_until(within: Duration, what: &str, mut done: impl FnMut() -> bool) {
    let start = std::time::Instant::now();
    while !done() {
        assert!(start.elapsed() < within, "{what}: not within {within:?}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// A local env of the same options, as the server builds it.
pub fn local(config: &serde_json::Value, n: usize, seed: u64) -> VecEnv {
    let cfg = EnvConfig::from_json(&config.to_string()).unwrap();
    baselines::make_env(cfg, n, seed).unwrap()
}

/// Deterministic actions in [-1.2, 1.2] for step `k`.
pub fn actions(k: usize, n: usize, salt: usize) -> Vec<f32> {
    (0..n)
        .map(|i| {
            let x = ((k * 7919 + i * 104_729 + salt * 15_485_863) % 1000) as f32 / 1000.0;
            2.4 * x - 1.2
        })
        .collect()
}

fn bits32(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Asserts that a remote step reply equals the local env's last step, bit for bit.
pub fn assert_same_step(remote: &StepReply, env: &VecEnv, what: &str) {
    let (n, d) = (env.num_envs(), env.obs_dim());
    assert_eq!((remote.n, remote.d), (n, d), "{what}: shape");
    assert_eq!(
        bits32(&remote.obs),
        bits32(env.observations()),
        "{what}: obs"
    );
    let rewards: Vec<u64> = env.rewards().map(f64::to_bits).collect();
    let got: Vec<u64> = remote.rewards.iter().map(|r| r.to_bits()).collect();
    assert_eq!(got, rewards, "{what}: rewards");
    assert_eq!(
        remote.terminated,
        env.terminated().collect::<Vec<_>>(),
        "{what}: terminated"
    );
    assert_eq!(
        remote.truncated,
        env.truncated().collect::<Vec<_>>(),
        "{what}: truncated"
    );
    assert_eq!(
        remote.reset_in_step,
        env.outputs().reset_in_step,
        "{what}: reset in step"
    );
    let ended: Vec<usize> = (0..n)
        .filter(|&i| remote.terminated[i] || remote.truncated[i])
        .collect();
    match &remote.final_obs {
        Some(f) => {
            assert!(
                !ended.is_empty(),
                "{what}: final obs without an ended episode"
            );
            for &i in &ended {
                assert_eq!(
                    bits32(&f[i * d..(i + 1) * d]),
                    bits32(&env.final_observations()[i * d..(i + 1) * d]),
                    "{what}: final obs of env {i}"
                );
            }
        }
        None => assert!(ended.is_empty(), "{what}: ended episodes without final obs"),
    }
    let summaries: Vec<serde_json::Value> = env
        .summaries()
        .enumerate()
        .filter_map(|(i, s)| s.map(|s| serde_json::json!({"env": i, "summary": s})))
        .collect();
    if summaries.is_empty() {
        assert!(remote.infos.is_null(), "{what}: infos without episodes");
    } else {
        assert_eq!(
            remote.infos["episodes"],
            serde_json::Value::Array(summaries),
            "{what}: summaries"
        );
    }
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(
        bits(&remote.jerk),
        bits(&env.jerks().collect::<Vec<_>>()),
        "{what}: jerk"
    );
    let residual = env.config().action_mode == env_core::ActionMode::Residual;
    assert_eq!(
        remote.base_current.is_some(),
        residual,
        "{what}: base currents sent"
    );
    if let (Some(b), Some(c)) = (&remote.base_current, &remote.clamp_load_ref) {
        assert_eq!(
            bits(b),
            bits(&env.base_currents().collect::<Vec<_>>()),
            "{what}: base currents"
        );
        let refs: Vec<f64> = env
            .clamp_load_refs()
            .map(|r| r.unwrap_or(f64::NAN))
            .collect();
        assert_eq!(bits(c), bits(&refs), "{what}: clamp-load references");
    }
}

/// Every value of a step reply as bits (NaN-safe equality), infos as JSON text.
pub fn reply_bits(r: &StepReply) -> (Vec<u64>, String) {
    let mut v: Vec<u64> = r.obs.iter().map(|x| u64::from(x.to_bits())).collect();
    v.extend(r.rewards.iter().chain(&r.jerk).map(|x| x.to_bits()));
    if let Some(c) = &r.clamp_load_ref {
        v.extend(c.iter().map(|x| x.to_bits()));
    }
    v.extend(
        r.terminated
            .iter()
            .chain(&r.truncated)
            .chain(&r.reset_in_step)
            .map(|&b| u64::from(b)),
    );
    if let Some(f) = &r.final_obs {
        v.extend(f.iter().map(|x| u64::from(x.to_bits())));
    }
    if let Some(b) = &r.base_current {
        v.extend(b.iter().map(|x| x.to_bits()));
    }
    (v, r.infos.to_string())
}

/// Asserts that two runs of step replies are equal bit for bit, naming the first difference.
pub fn assert_same_run(a: &[StepReply], b: &[StepReply], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(reply_bits(x) == reply_bits(y), "{what}: step {k} differs");
    }
}

/// A `clutch-zenoh-server` process (and its endpoint), killed on drop.
pub struct ServerProcess(pub std::process::Child, pub String);

impl ServerProcess {
    /// Starts the binary with `args` and waits (bounded) until it accepts TCP on `port`.
    pub fn start(port: u16, args: &[&str]) -> Self {
        let child = std::process::Command::new(env!("CARGO_BIN_EXE_clutch-zenoh-server"))
            .args(args)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("server binary starts");
        let p = ServerProcess(child, endpoint(port));
        wait_port(port, Duration::from_secs(20));
        p
    }

    /// SIGKILL, no clean-up: what a crash or a lost host looks like.
    pub fn kill(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl Drop for ServerProcess {
    fn drop(&mut self) {
        self.kill();
    }
}

/// A server process `name` of request limit `limit` \[bytes\], a client of it (60 s timeout:
/// sending large requests on a loaded machine takes a while) and a session of 2 envs of it,
/// reset and stepped once.
pub fn limited_server(name: &str, limit: usize) -> (ServerProcess, Client, RemoteEnv) {
    let port = free_port();
    let ep = endpoint(port);
    let limit = limit.to_string();
    let args = ["--listen", &ep, "--name", name, "--log", "warn"];
    let server = ServerProcess::start(
        port,
        &[&args[..], &["--max-request-bytes", &limit]].concat(),
    );
    let c = Client::new(client_config(&[&ep]), "clutch", Duration::from_secs(60)).unwrap();
    c.wait_for_server(Duration::from_secs(20)).unwrap();
    let mut env = c
        .open(name, 2, 1, serde_json::json!({"threads": 1}))
        .unwrap();
    env.reset(None, None).unwrap();
    env.step(&[0.0, 0.0]).unwrap();
    (server, c, env)
}

/// Waits (bounded) until 127.0.0.1:`port` accepts a TCP connection.
pub fn wait_port(port: u16, within: Duration) {
    let start = std::time::Instant::now();
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(start.elapsed() < within, "nothing listens on port {port}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// A `/proc/<pid>/status` field in bytes (`VmRSS`, `VmHWM`).
pub fn status_bytes(pid: u32, field: &str) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).expect("/proc status");
    let line = status
        .lines()
        .find(|l| l.starts_with(&format!("{field}:")))
        .unwrap_or_else(|| panic!("{field} in /proc/{pid}/status"));
    let kib: u64 = line
        .split_whitespace()
        .nth(1)
        .and_then(|v| v.parse().ok())
        .expect("a number of kB");
    kib * 1024
}
