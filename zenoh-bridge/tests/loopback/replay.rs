//! The attacks of issue 36 (SECURITY.md's threat table), each a local attacker with its own
//! Zenoh session on the server's endpoint: replies that do not answer the request in flight
//! (a forged Zenoh `Timeout`, a replayed old genuine reply) are discarded, replayed requests
//! are served nothing and take no queue slot, a sniffed client id takes nothing of its
//! owner's quota, sessions of peers that never claim them or that leave are released, the
//! server's memory after a flood of requests under the limit returns near idle, and the
//! default deployment's Unix-domain socket refuses what is not private to its user.

use crate::common::*;
use serde_json::json;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::Duration;
use zenoh::bytes::ZBytes;
use zenoh::query::{ConsolidationMode, Query};
use zenoh::Wait;
use zenoh_bridge::client::{client_config, Client, ClientError};
use zenoh_bridge::protocol::{self, ErrorCode, MsgType};
use zenoh_bridge::{Limits, Server, ServerOptions};

/// A reply's payload and attachment, as the attacker keeps it to send it again.
type Sample = (ZBytes, Option<ZBytes>);

/// Hang guard of the polls below (what they wait for takes milliseconds).
const GUARD: Duration = Duration::from_secs(20);

/// A queryable of `z` on `key_expr` whose queries go to the returned channel (to be answered
/// off Zenoh's threads).
/// Copies of a query already received (the attacker's own replays reach its queryable too)
/// are not passed on.
fn intercept(
    z: &zenoh::Session,
    key_expr: &str,
) -> (zenoh::query::Queryable<()>, mpsc::Receiver<Query>) {
    let (tx, rx) = mpsc::channel();
    let seen = Mutex::new(std::collections::HashSet::new());
    let q = z
        .declare_queryable(key_expr)
        .callback(move |q| {
            let copy = (
                q.key_expr().as_str().to_string(),
                bytes_of(q.payload()),
                bytes_of(q.attachment()),
            );
            if seen.lock().unwrap().insert(copy) {
                let _ = tx.send(q);
            }
        })
        .wait()
        .unwrap();
    (q, rx)
}

/// Waits until the attacker's queryable receives queries sent by `c` on `probe_key`; the
/// probes it received are dropped.
fn wait_intercepting(c: &Client, probe_key: &str, rx: &mpsc::Receiver<Query>) {
    let mut id = 0;
    wait_until(GUARD, "the attacker's queryable receives queries", || {
        id += 1;
        let p = c.send(probe_key, protocol::encode_empty(MsgType::Spec, id), None);
        drop(p);
        rx.recv_timeout(Duration::from_millis(200)).is_ok()
    });
    while rx.try_recv().is_ok() {}
}

/// A server `name` of `limits`, an attacker's session intercepting `key_expr` (checked with
/// probes on `probe_key`), and a client.
struct UnderAttack {
    port: u16,
    server: Server,
    z: zenoh::Session,
    _q: zenoh::query::Queryable<()>,
    queries: mpsc::Receiver<Query>,
    c: Client,
}

fn under_attack(name: &str, limits: Limits, key_expr: &str, probe_key: &str) -> UnderAttack {
    let port = free_port();
    let options = ServerOptions {
        limits,
        ..ServerOptions::default()
    };
    let server = start_server(port, name, options);
    let z = attacker(port);
    let (_q, queries) = intercept(&z, key_expr);
    let c = client(port);
    wait_intercepting(&c, probe_key, &queries);
    UnderAttack {
        port,
        server,
        z,
        _q,
        queries,
        c,
    }
}

fn bytes_of(z: Option<&ZBytes>) -> Vec<u8> {
    z.map(|b| b.to_bytes().into_owned()).unwrap_or_default()
}

/// Sends a byte-identical copy of `q` (key, payload, attachment) from `z`, its replies to
/// `on_reply`.
fn replay(
    z: &zenoh::Session,
    q: &Query,
    on_reply: impl Fn(zenoh::query::Reply) + Send + Sync + 'static,
) {
    let _ = z
        .get(q.key_expr().clone())
        .payload(bytes_of(q.payload()))
        .attachment(bytes_of(q.attachment()))
        .consolidation(ConsolidationMode::None)
        .callback(on_reply)
        .wait();
}

/// Opens `n` envs on `server`, resets them and steps them `steps` times (actions of `salt`),
/// every step bit-identical to a local env's (`what`: the condition, for the messages).
fn steps_as_locally(
    c: &Client,
    server: &str,
    n: usize,
    steps: usize,
    salt: usize,
    what: &str,
) -> zenoh_bridge::RemoteEnv {
    let cfg = json!({"threads": 1, "time_limit": 0.05});
    let mut r = c.open(server, n, 5, cfg.clone()).unwrap();
    let mut env = local(&cfg, n, 5);
    r.reset(None, None).unwrap();
    env.reset(None, None).unwrap();
    for k in 0..steps {
        let a = actions(k, n, salt);
        let out = r
            .step(&a)
            .unwrap_or_else(|e| panic!("step {k} {what}: {e}"));
        env.step(&a).unwrap();
        assert_same_step(&out, &env, &format!("step {k} {what}"));
    }
    r
}

fn error_code(reply: &[u8]) -> Option<ErrorCode> {
    let f = protocol::decode_frame(reply, usize::MAX).ok()?;
    protocol::reply_error(&f).map(|e| e.code)
}

#[test]
fn a_forged_timeout_and_a_replayed_old_reply_arriving_first_are_discarded() {
    // Every part bound: a part left to `..` would be dropped here (the server with it).
    let UnderAttack {
        server: _server,
        _q,
        z,
        queries,
        c,
        ..
    } = under_attack(
        "victim",
        Limits::default(),
        "clutch/victim/*/step",
        "clutch/victim/0000000000000000/step",
    );
    // The attacker answers every step request at once with a forged Zenoh error `Timeout`
    // and with what the server answered to its replay of the previous step request (under
    // protocol 2: that request's genuine, correctly tagged reply). A step of many envs keeps
    // the server's own reply behind them.
    let replayer = z.clone();
    let forged = Arc::new(AtomicU64::new(0));
    let counted = forged.clone();
    let attack = std::thread::spawn(move || {
        let old: Arc<Mutex<Option<Sample>>> = Arc::default();
        for q in queries {
            let _ = q.reply_err("Timeout").wait();
            if let Some((payload, att)) = old.lock().unwrap().clone() {
                let mut reply = q.reply(q.key_expr().clone(), payload);
                if let Some(a) = att {
                    reply = reply.attachment(a);
                }
                let _ = reply.wait();
            }
            counted.fetch_add(1, Ordering::SeqCst);
            // Replay this request; its answer is the "old reply" of the next step.
            let store = old.clone();
            replay(&replayer, &q, move |r| {
                if let Ok(s) = r.result() {
                    *store.lock().unwrap() = Some((s.payload().clone(), s.attachment().cloned()));
                }
            });
        }
    });
    let steps = 100;
    let r = steps_as_locally(&c, "victim", 256, steps, 0, "under attack");
    // The attacker handled every step request (it may lag behind the victim).
    wait_until(GUARD, "the attacker answered every step", || {
        forged.load(Ordering::SeqCst) >= steps as u64
    });
    assert!(
        r.discarded() > 0,
        "the attacker's replies reached the client"
    );
    // The server stepped once per client step.
    assert_eq!(c.info("victim").unwrap()["steps"], steps);
    r.close().unwrap();
    z.close().wait().unwrap();
    let _ = attack.join();
}

#[test]
fn replayed_requests_return_nothing_and_take_no_queue_slot() {
    // A queue of 2: a replay that took a slot would make the victim's steps `busy`.
    let limits = Limits {
        queue_depth: 2,
        ..Limits::default()
    };
    // Every part bound: a part left to `..` would be dropped here (the server with it).
    let UnderAttack {
        server: _server,
        _q,
        z,
        queries,
        c,
        ..
    } = under_attack(
        "victim",
        limits,
        "clutch/victim/*/*",
        "clutch/victim/0000000000000000/spec",
    );
    // Every sniffed request replayed 10 times; every reply the attacker gets is kept.
    let got: Arc<Mutex<Vec<Vec<u8>>>> = Arc::default();
    let sent = Arc::new(AtomicU64::new(0));
    let (replayer, store, count) = (z.clone(), got.clone(), sent.clone());
    let attack = std::thread::spawn(move || {
        for q in queries {
            for _ in 0..10 {
                let store = store.clone();
                count.fetch_add(1, Ordering::SeqCst);
                replay(&replayer, &q, move |r| {
                    let bytes = match r.result() {
                        Ok(s) => s.payload().to_bytes().into_owned(),
                        Err(e) => e.payload().to_bytes().into_owned(),
                    };
                    store.lock().unwrap().push(bytes);
                });
            }
        }
    });
    let steps = 50;
    let r = steps_as_locally(&c, "victim", 4, steps, 1, "under a replay flood");
    r.close().unwrap();
    // Every replay answered (one reply each: the server's), with nothing but `replayed` (or,
    // for those arriving after the close, `unknown_session`).
    wait_until(GUARD, "every replay answered", || {
        let s = sent.load(Ordering::SeqCst) as usize;
        s >= 10 * (steps + 2) && got.lock().unwrap().len() >= s
    });
    let got = got.lock().unwrap();
    for reply in got.iter() {
        assert!(
            matches!(
                error_code(reply),
                Some(ErrorCode::Replayed | ErrorCode::UnknownSession)
            ),
            "a replay was answered with {} bytes of something else",
            reply.len()
        );
    }
    assert_eq!(c.info("victim").unwrap()["steps"], steps);
    z.close().wait().unwrap();
    let _ = attack.join();
}

#[test]
fn a_sniffed_client_id_takes_nothing_of_its_owners_quota() {
    let limits = Limits {
        max_sessions_per_client: 2,
        ..Limits::default()
    };
    let UnderAttack {
        port,
        server,
        _q,
        z,
        queries,
        c,
    } = under_attack("quota", limits, "clutch/quota/open", "clutch/quota/open");
    let cfg = json!({"threads": 1});
    let first = c.open("quota", 1, 0, cfg.clone()).unwrap();
    let q = queries.recv_timeout(GUARD).expect("the sniffed open");
    let (key, payload, att) = (
        q.key_expr().as_str().to_string(),
        bytes_of(q.payload()),
        bytes_of(q.attachment()),
    );
    drop(q);
    let thief = Client::new(
        client_config(&[&endpoint(port)]),
        "clutch",
        Duration::from_secs(5),
    )
    .unwrap();
    // The sniffed open replayed as it is, and the client id in an open of the thief's own.
    for _ in 0..3 {
        let (reply, _) = thief
            .request_with(&key, payload.clone(), Some(att.clone()))
            .unwrap();
        assert_eq!(error_code(&reply), Some(ErrorCode::Replayed));
    }
    let text = std::str::from_utf8(&payload[protocol::HEADER_LEN..]).unwrap();
    let sniffed: serde_json::Value = serde_json::from_str(text).unwrap();
    let client_id = sniffed["client"].as_str().unwrap();
    let body = json!({"num_envs": 1, "client": client_id});
    let own = protocol::encode(MsgType::Open, 0, 0, 0, 0, &[], body.to_string().as_bytes());
    for attachment in [None, Some(att.clone()), Some(vec![0; 72])] {
        let (reply, _) = thief.request_with(&key, own.clone(), attachment).unwrap();
        assert_eq!(error_code(&reply), Some(ErrorCode::InvalidArgument));
    }
    assert_eq!(server.session_count(), 1);
    // The owner still opens its second session.
    let second = c.open("quota", 1, 0, cfg.clone()).unwrap();
    let third = c.open("quota", 1, 0, cfg).unwrap_err();
    assert_eq!(third.code(), Some(ErrorCode::LimitExceeded), "{third}");
    drop((first, second));
    z.close().wait().unwrap();
}

#[test]
fn sessions_never_claimed_or_of_peers_gone_are_released() {
    let port = free_port();
    let options = ServerOptions {
        limits: Limits {
            claim_timeout: Duration::from_secs(1),
            ..Limits::default()
        },
        ..ServerOptions::default()
    };
    let server = start_server(port, "reap", options);
    let c = client(port);
    // Raw opens that never declare their client token (the attack of issue 36: 64 of them
    // held every slot for the idle timeout).
    let body = json!({"num_envs": 1, "config": {"threads": 1}});
    let open = protocol::encode(MsgType::Open, 0, 0, 0, 0, &[], body.to_string().as_bytes());
    for _ in 0..3 {
        let (reply, _) = c.request("clutch/reap/open", open.clone()).unwrap();
        assert_eq!(reply[6], MsgType::OpenOk as u8);
    }
    assert_eq!(server.session_count(), 3);
    let start = std::time::Instant::now();
    wait_until(GUARD, "token-less sessions released", || {
        server.session_count() == 0
    });
    let took = start.elapsed();
    assert!(took < Duration::from_secs(10), "released after {took:?}");
    // A client that leaves without closing (its Zenoh session ends): released too.
    let peer = client(port);
    let env = peer.open("reap", 1, 0, json!({"threads": 1})).unwrap();
    assert_eq!(server.session_count(), 1);
    std::mem::forget(env); // no close request
    peer.close();
    let start = std::time::Instant::now();
    wait_until(GUARD, "the departed peer's session released", || {
        server.session_count() == 0
    });
    let took = start.elapsed();
    assert!(took < Duration::from_secs(10), "released after {took:?}");
}

#[test]
fn the_memory_after_a_flood_of_requests_under_the_limit_returns_near_idle() {
    let limit: usize = 16 << 20;
    let (server, c, mut env) = limited_server("flood", limit);
    let pid = server.0.id();
    let idle = status_bytes(pid, "VmRSS");
    // 48 requests just under the limit, 8 at a time, on a session key without its tag: each
    // is received whole, copied and refused.
    let payload = vec![7u8; limit - 1024];
    let key = env.key(MsgType::Restore);
    for _ in 0..6 {
        let pending: Vec<_> = (0..8)
            .map(|_| c.send(&key, payload.clone(), Some(vec![0; 40])).unwrap())
            .collect();
        for p in pending {
            let (reply, _) = p.wait_for(|_| true).unwrap();
            assert_eq!(error_code(&reply), Some(ErrorCode::UnknownSession));
        }
    }
    let peak = status_bytes(pid, "VmHWM");
    let bound = idle + (64 << 20);
    wait_until(
        Duration::from_secs(60),
        "RSS back within 64 MiB of idle",
        || status_bytes(pid, "VmRSS") <= bound,
    );
    let after = status_bytes(pid, "VmRSS");
    eprintln!(
        "flood: idle {} MiB, peak {} MiB, after {} MiB",
        idle >> 20,
        peak >> 20,
        after >> 20
    );
    env.step(&[0.0, 0.0]).unwrap();
}

/// A Zenoh peer listening on `endpoint` that plays the server `name`: liveliness token, and
/// answers to info and open (observations of 42 would follow).
fn impostor(endpoint: &str, name: &str) -> (zenoh::Session, Vec<Box<dyn std::any::Any>>) {
    let mut cfg = zenoh::Config::default();
    cfg.insert_json5("mode", "\"peer\"").unwrap();
    cfg.insert_json5("listen/endpoints", &json!([endpoint]).to_string())
        .unwrap();
    cfg.insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    let z = zenoh::open(cfg).wait().unwrap();
    let token = z
        .liveliness()
        .declare_token(format!("clutch/{name}/alive"))
        .wait()
        .unwrap();
    let q = z
        .declare_queryable(format!("clutch/{name}/**"))
        .callback(|q| {
            let id = protocol::peek_request_id(&bytes_of(q.payload()));
            let body = json!({"server": "victim", "session": "0000000000000000",
                              "token": "00".repeat(32), "spec": {"obs_dim": 1}});
            let t = if q.key_expr().as_str().ends_with("/info") {
                MsgType::InfoOk
            } else {
                MsgType::OpenOk
            };
            let reply = protocol::encode_json_reply(t, id, body.to_string().as_bytes());
            let _ = q.reply(q.key_expr().clone(), reply).wait();
        })
        .wait()
        .unwrap();
    (z, vec![Box::new(token), Box::new(q)])
}

#[test]
fn the_default_deployments_socket_is_private_and_an_impostor_is_refused_by_name() {
    use std::os::unix::fs::PermissionsExt;
    let base = std::env::temp_dir().join(format!("clutch-deploy-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    // The default deployment in a directory of its own: the server creates it, mode 0700.
    let dir = base.join("private");
    let ep = zenoh_bridge::local::endpoint_in(&dir);
    let mut cfg = zenoh_bridge::default_zenoh_config();
    cfg.insert_json5("listen/endpoints", &json!([ep]).to_string())
        .unwrap();
    let options = ServerOptions {
        name: Some("victim".into()),
        ..ServerOptions::default()
    };
    let server = Server::start(cfg, options.clone()).unwrap();
    let mode = std::fs::metadata(&dir).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o700);
    let c = Client::connect(&[&ep]).unwrap();
    assert_eq!(c.wait_for_server(GUARD).unwrap(), "victim");
    let mut env = c.open("victim", 2, 1, json!({"threads": 1})).unwrap();
    env.reset(None, None).unwrap();
    env.step(&[0.0, 0.0]).unwrap();
    env.close().unwrap();
    c.close();
    server.shutdown();
    // The server is down; its address is in a directory another user could have made or
    // entered (here: mode 0777, and another owner when the suite runs as root): an impostor
    // listens there. A new client refuses the endpoint by name, before connecting.
    let open_dir = base.join("open");
    std::fs::create_dir_all(&open_dir).unwrap();
    std::fs::set_permissions(&open_dir, std::fs::Permissions::from_mode(0o777)).unwrap();
    // SAFETY: `geteuid` has no preconditions.
    if unsafe { libc::geteuid() } == 0 {
        std::os::unix::fs::chown(&open_dir, Some(65534), Some(65534)).unwrap();
    }
    let fake_ep = zenoh_bridge::local::endpoint_in(&open_dir);
    let (fake, _held) = impostor(&fake_ep, "victim");
    let e = Client::connect(&[&fake_ep]).unwrap_err();
    assert!(matches!(e, ClientError::Untrusted(_)), "{e}");
    let text = e.to_string();
    assert!(text.contains("not private to this user"), "{text}");
    assert!(text.contains(&open_dir.display().to_string()), "{text}");
    // Nor does a server start there.
    let mut cfg = zenoh_bridge::default_zenoh_config();
    cfg.insert_json5("listen/endpoints", &json!([fake_ep]).to_string())
        .unwrap();
    let refused = Server::start(cfg, options).unwrap_err();
    assert!(refused.to_string().contains("listen"), "{refused}");
    fake.close().wait().unwrap();
    let _ = std::fs::remove_dir_all(&base);
}
