//! Several sessions on one server: two clients with two sessions stepped interleaved stay
//! isolated (each equals its own local env); limits; close; request ordering and
//! retransmission; idle sessions are reaped.

use crate::common::*;
use serde_json::json;
use std::time::{Duration, Instant};
use zenoh_bridge::protocol::{self, MsgType};
use zenoh_bridge::{ErrorCode, Limits, ServerOptions};

#[test]
fn two_clients_two_sessions_interleaved() {
    let port = free_port();
    let server = start_server(port, "shared", ServerOptions::default());
    let (c1, c2) = (client(port), client(port));
    let cfg1 = json!({"time_limit": 0.05, "threads": 1});
    let cfg2 = json!({"time_limit": 0.07, "action_mode": "residual", "threads": 1});
    let mut r1 = c1.open("shared", 3, 1, cfg1.clone()).unwrap();
    let mut r2 = c2.open("shared", 5, 1, cfg2.clone()).unwrap();
    assert_ne!(r1.id(), r2.id());
    assert_eq!(server.session_count(), 2);
    let (mut l1, mut l2) = (local(&cfg1, 3, 1), local(&cfg2, 5, 1));
    r1.reset(None, None).unwrap();
    l1.reset(None, None).unwrap();
    r2.reset(None, None).unwrap();
    l2.reset(None, None).unwrap();
    // Interleaved from two threads: each session's requests are its own.
    let t1 = std::thread::spawn(move || {
        for k in 0..120 {
            let a = actions(k, 3, 1);
            let r = r1.step(&a).unwrap();
            l1.step(&a).unwrap();
            assert_same_step(&r, &l1, &format!("session 1 step {k}"));
        }
        r1
    });
    for k in 0..120 {
        let a = actions(k, 5, 2);
        let r = r2.step(&a).unwrap();
        l2.step(&a).unwrap();
        assert_same_step(&r, &l2, &format!("session 2 step {k}"));
    }
    let r1 = t1.join().unwrap();
    r1.close().unwrap();
    r2.close().unwrap();
    assert_eq!(server.session_count(), 0);
}

#[test]
fn a_closed_or_unknown_session_is_refused() {
    let port = free_port();
    let _server = start_server(port, "iso", ServerOptions::default());
    let c = client(port);
    let mut r = c.open("iso", 2, 0, json!({})).unwrap();
    r.reset(None, None).unwrap();
    let key = r.key(MsgType::Step).replace(r.id(), "0123456789abcdef");
    let reply = c
        .request(&key, protocol::encode_step(1, &[0.0, 0.0]))
        .unwrap()
        .0;
    let e = protocol::decode_reply(&reply, MsgType::StepOk, 1).unwrap_err();
    assert_eq!(e.code, ErrorCode::UnknownSession);
    let step_key = r.key(MsgType::Step);
    let next = r.next_request_id();
    r.close().unwrap();
    let reply = c
        .request(&step_key, protocol::encode_step(next + 1, &[0.0, 0.0]))
        .unwrap()
        .0;
    let e = protocol::decode_reply(&reply, MsgType::StepOk, next + 1).unwrap_err();
    assert_eq!(e.code, ErrorCode::UnknownSession);
}

#[test]
fn limits_are_enforced() {
    let port = free_port();
    let options = ServerOptions {
        limits: Limits {
            max_sessions: 2,
            max_envs: 8,
            ..Limits::default()
        },
        ..ServerOptions::default()
    };
    let _server = start_server(port, "limits", options);
    let c = client(port);
    let e = c.open("limits", 9, 0, json!({})).unwrap_err();
    assert_eq!(e.code(), Some(ErrorCode::LimitExceeded), "{e}");
    let e = c.open("limits", 0, 0, json!({})).unwrap_err();
    assert_eq!(e.code(), Some(ErrorCode::InvalidArgument), "{e}");
    let e = c
        .open("limits", 1, 0, json!({"time_limit": -1.0}))
        .unwrap_err();
    assert_eq!(e.code(), Some(ErrorCode::InvalidArgument));
    assert!(e.to_string().contains("time_limit"), "{e}");
    let e = c
        .open("limits", 1, 0, json!({"no_such_option": 1}))
        .unwrap_err();
    assert!(e.to_string().contains("no_such_option"), "{e}");
    let a = c.open("limits", 8, 0, json!({})).unwrap();
    let _b = c.open("limits", 1, 0, json!({})).unwrap();
    let e = c.open("limits", 1, 0, json!({})).unwrap_err();
    assert_eq!(e.code(), Some(ErrorCode::LimitExceeded), "{e}");
    a.close().unwrap();
    let _c = c.open("limits", 1, 0, json!({})).unwrap();
}

#[test]
fn requests_are_sequenced_and_retransmissions_answered_once() {
    let port = free_port();
    let _server = start_server(port, "seq", ServerOptions::default());
    let c = client(port);
    let cfg = json!({"threads": 1});
    let mut r = c.open("seq", 2, 4, cfg.clone()).unwrap();
    let key = r.key(MsgType::Step);
    let code = |reply: Vec<u8>, id| {
        protocol::decode_reply(&reply, MsgType::StepOk, id)
            .unwrap_err()
            .code
    };
    // Step before the first reset.
    let reply = r
        .send_raw(&key, protocol::encode_step(1, &[0.0, 0.0]))
        .unwrap();
    assert_eq!(code(reply, 1), ErrorCode::OutOfOrder);
    r.reset(None, None).unwrap(); // id 1
    let mut env = local(&cfg, 2, 4);
    env.reset(None, None).unwrap();
    // Ids increase with gaps allowed: 5 is new.
    let first = r
        .send_raw(&key, protocol::encode_step(5, &[0.3, -0.3]))
        .unwrap();
    env.step(&[0.3, -0.3]).unwrap();
    // The same bytes again: a retransmission answered with the same reply, not a step.
    let again = r
        .send_raw(&key, protocol::encode_step(5, &[0.3, -0.3]))
        .unwrap();
    assert_eq!(first, again);
    // The same id with other content, an older id, the same id on another type: refused,
    // with an error that names no expected id.
    for (k, bytes) in [
        (key.clone(), protocol::encode_step(5, &[0.3, 0.3])),
        (key.clone(), protocol::encode_step(3, &[0.3, -0.3])),
        (r.key(MsgType::Reset), protocol::encode_reset(5, None, None)),
    ] {
        let reply = r.send_raw(&k, bytes).unwrap();
        let f = protocol::decode_frame(&reply, usize::MAX).unwrap();
        let e = protocol::reply_error(&f).unwrap();
        assert_eq!(e.code, ErrorCode::OutOfOrder, "{k}");
        assert!(
            !e.message.contains('6'),
            "names no expected id: {}",
            e.message
        );
    }
    // The session continues at any newer id as the local env does.
    let reply = r
        .send_raw(&key, protocol::encode_step(6, &[0.5, 0.5]))
        .unwrap();
    env.step(&[0.5, 0.5]).unwrap();
    let f = protocol::decode_reply(&reply, MsgType::StepOk, 6).unwrap();
    assert_same_step(
        &protocol::StepReply::decode(&f).unwrap(),
        &env,
        "after ordering errors",
    );
}

#[test]
fn idle_sessions_are_reaped() {
    let port = free_port();
    let options = ServerOptions {
        limits: Limits {
            session_timeout: Some(Duration::from_millis(300)),
            ..Limits::default()
        },
        ..ServerOptions::default()
    };
    let server = start_server(port, "reap", options);
    let c = client(port);
    let mut r = c.open("reap", 1, 0, json!({})).unwrap();
    r.reset(None, None).unwrap();
    let start = Instant::now();
    while server.session_count() > 0 && start.elapsed() < Duration::from_secs(5) {
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_eq!(server.session_count(), 0, "reaped within 5 s");
    let e = r.step(&[0.0]).unwrap_err();
    assert_eq!(e.code(), Some(ErrorCode::UnknownSession), "{e}");
}
