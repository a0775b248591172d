//! A local attacker on loopback (SECURITY.md): a process with its own Zenoh session on the
//! server's endpoint that sniffs every request (a `clutch/**` queryable), forges replies,
//! plays a fake server and plants liveliness tokens. It cannot use a session it did not
//! open, make a client accept a forged reply or a fake server, or stop a client from
//! constructing; under the access-control example it cannot even declare the queryable or
//! the tokens.

use crate::common::*;
use serde_json::json;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use zenoh::Wait;
use zenoh_bridge::client::{client_config, Client, ShardedEnv};
use zenoh_bridge::protocol::{self, MsgType};
use zenoh_bridge::{ErrorCode, ServerOptions};

type Seen = Arc<Mutex<Vec<(String, Vec<u8>, Option<Vec<u8>>)>>>;

/// A `key_expr` queryable of `z` that records every query (key, payload, attachment) and
/// answers with `forge` (if it returns bytes; with a made-up tag).
fn sniff(
    z: &zenoh::Session,
    key_expr: &str,
    forge: impl Fn(&str, &[u8]) -> Option<Vec<u8>> + Send + Sync + 'static,
) -> (zenoh::query::Queryable<()>, Seen) {
    let seen: Seen = Arc::default();
    let log = seen.clone();
    let q = z
        .declare_queryable(key_expr)
        .callback(move |q| {
            let key = q.key_expr().as_str().to_string();
            let payload = q
                .payload()
                .map(|p| p.to_bytes().into_owned())
                .unwrap_or_default();
            let tag = q.attachment().map(|a| a.to_bytes().into_owned());
            if let Some(bytes) = forge(&key, &payload) {
                let _ = q
                    .reply(q.key_expr().clone(), bytes)
                    .attachment(vec![0x5a; 32])
                    .wait();
            }
            log.lock().unwrap().push((key, payload, tag));
        })
        .wait()
        .unwrap();
    // Let the declaration reach the server peer.
    std::thread::sleep(Duration::from_millis(500));
    (q, seen)
}

fn error_code(reply: &[u8]) -> ErrorCode {
    let f = protocol::decode_frame(reply, usize::MAX).unwrap();
    protocol::reply_error(&f).expect("an error reply").code
}

#[test]
fn a_sniffing_process_cannot_use_a_session() {
    let port = free_port();
    let server = start_server(port, "victim", ServerOptions::default());
    let z = attacker(port);
    let (_q, seen) = sniff(&z, "clutch/**", |_, _| None);
    let c = client(port);
    let cfg = json!({"threads": 1, "time_limit": 0.05});
    let mut r = c.open("victim", 2, 3, cfg.clone()).unwrap();
    let mut env = local(&cfg, 2, 3);
    r.reset(None, None).unwrap();
    env.reset(None, None).unwrap();
    for k in 0..5 {
        let a = actions(k, 2, 0);
        let out = r.step(&a).unwrap();
        env.step(&a).unwrap();
        assert_same_step(&out, &env, "victim");
    }
    let sniffed = seen.lock().unwrap().clone();
    let (step_key, _, step_tag) = sniffed
        .iter()
        .rev()
        .find(|(k, _, _)| k.ends_with("/step") && k.contains(r.id()))
        .expect("the sniffer saw the victim's steps")
        .clone();
    assert_eq!(step_key, r.key(MsgType::Step));
    let step_tag = step_tag.expect("session requests carry a tag");
    // The open reply, with the token, went to the victim only: no sniffed request holds it.
    let attacker_client = Client::new(
        client_config(&[&endpoint(port)]),
        "clutch",
        Duration::from_secs(3),
    )
    .unwrap();
    for tag in [None, Some(step_tag), Some(vec![7u8; 32])] {
        for op in [MsgType::Snapshot, MsgType::Close, MsgType::Spec] {
            let key = r.key(op);
            let reply = attacker_client
                .send(&key, protocol::encode_empty(op, 1_000), tag.clone())
                .unwrap()
                .wait_for(|_| true)
                .unwrap()
                .0;
            assert_eq!(error_code(&reply), ErrorCode::UnknownSession, "{key}");
        }
    }
    assert_eq!(
        server.session_count(),
        1,
        "the victim's session is still open"
    );
    for k in 5..40 {
        let a = actions(k, 2, 0);
        let out = r.step(&a).unwrap();
        env.step(&a).unwrap();
        assert_same_step(&out, &env, &format!("victim step {k} after the attack"));
    }
    r.close().unwrap();
}

/// A step reply of `n` envs of dimension `d` with reward 1.5 everywhere, for request `id`.
fn forged_step(id: u64, n: usize, d: usize) -> Vec<u8> {
    let mut bin = Vec::new();
    for _ in 0..2 * n {
        bin.extend_from_slice(&1.5f64.to_le_bytes());
    }
    for _ in 0..n * d {
        bin.extend_from_slice(&0.25f32.to_le_bytes());
    }
    bin.extend(std::iter::repeat_n(0u8, 2 * n));
    protocol::encode(MsgType::StepOk, 0, id, n, d, &bin, &[])
}

#[test]
fn a_forged_reply_is_not_accepted() {
    let port = free_port();
    let server = start_server(port, "target", ServerOptions::default());
    let n = 4;
    let d = {
        let c = client(port);
        let r = c.open("target", n, 0, json!({"threads": 1})).unwrap();
        let d = r.obs_dim();
        r.close().unwrap();
        d
    };
    let z = attacker(port);
    // Answers every request at once: open with a session of its own, steps with 1.5 A...
    // rewards, resets with an untagged `unknown_session` error.
    let (_q, seen) = sniff(&z, "clutch/target/**", move |key, payload| {
        let id = protocol::peek_request_id(payload);
        if key.ends_with("/open") {
            let body = json!({"session": "0000000000000000", "token": "00".repeat(32),
                              "spec": {"obs_dim": d}});
            Some(protocol::encode_json_reply(
                MsgType::OpenOk,
                id,
                body.to_string().as_bytes(),
            ))
        } else if key.ends_with("/step") {
            Some(forged_step(id, n, d))
        } else if key.ends_with("/reset") {
            Some(protocol::encode_error(
                id,
                &zenoh_bridge::ProtoError::new(ErrorCode::UnknownSession, "forged"),
            ))
        } else {
            None
        }
    });
    let c = client(port);
    let cfg = json!({"threads": 1, "time_limit": 0.05});
    let mut r = c.open("target", n, 1, cfg.clone()).unwrap();
    assert_ne!(
        r.id(),
        "0000000000000000",
        "the fake open reply was ignored"
    );
    assert_eq!(server.session_count(), 1);
    let mut env = local(&cfg, n, 1);
    r.reset(None, None).unwrap();
    env.reset(None, None).unwrap();
    for k in 0..50 {
        let a = actions(k, n, 0);
        let out = r.step(&a).unwrap();
        env.step(&a).unwrap();
        assert_same_step(&out, &env, &format!("step {k} under forged replies"));
    }
    std::thread::sleep(Duration::from_millis(300)); // the last callbacks may still run
    let forged = seen
        .lock()
        .unwrap()
        .iter()
        .filter(|(k, _, _)| k.ends_with("/step"))
        .count();
    assert!(forged >= 50, "the attacker answered every step ({forged})");
}

#[test]
fn a_fake_server_and_a_fake_liveliness_token_are_ignored() {
    let port = free_port();
    let _server = start_server(port, "real", ServerOptions::default());
    let z = attacker(port);
    // A fake server named before the real one, answering info and open.
    let _fake_alive = z
        .liveliness()
        .declare_token("clutch/aaa/alive")
        .wait()
        .unwrap();
    let (_q, seen) = sniff(&z, "clutch/aaa/**", |key, payload| {
        let id = protocol::peek_request_id(payload);
        if key.ends_with("/info") {
            Some(protocol::encode_json_reply(
                MsgType::InfoOk,
                id,
                b"{\"server\":\"aaa\"}",
            ))
        } else if key.ends_with("/open") {
            let body = json!({"session": "0000000000000000", "token": "00".repeat(32),
                              "spec": {"obs_dim": 1}});
            Some(protocol::encode_json_reply(
                MsgType::OpenOk,
                id,
                body.to_string().as_bytes(),
            ))
        } else {
            None
        }
    });
    let c = client(port);
    assert_eq!(c.servers().unwrap(), vec!["real".to_string()]);
    assert_eq!(c.wait_for_server(Duration::from_secs(5)).unwrap(), "real");
    // A client constructs over the servers it found, and all its envs are on the real one.
    let names = c.servers().unwrap();
    let list: Vec<(&Client, &str)> = names.iter().map(|s| (&c, s.as_str())).collect();
    let mut sharded = ShardedEnv::open(&list, 6, 0, json!({"threads": 1})).unwrap();
    assert_eq!(sharded.shards().len(), 1);
    assert_eq!(sharded.shards()[0].server(), "real");
    sharded.reset(None, None).unwrap();
    sharded.step(&[0.0; 6]).unwrap();
    // A token with the real server's name, planted and withdrawn: the server is not lost.
    let planted = z
        .liveliness()
        .declare_token("clutch/real/alive")
        .wait()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    planted.undeclare().wait().unwrap();
    std::thread::sleep(Duration::from_millis(300));
    assert!(!sharded.shards()[0].server_lost());
    sharded.step(&[0.0; 6]).unwrap();
    sharded.close().unwrap();
    assert!(
        !seen
            .lock()
            .unwrap()
            .iter()
            .any(|(k, _, _)| k.ends_with("/open")),
        "no open went to the fake server"
    );
}
