//! Every kind of malformed request, sent over Zenoh, is answered with an error reply of its
//! code, and changes nothing: afterwards the session's snapshot is the same and it steps on
//! exactly as a local env.

use crate::common::*;
use serde_json::json;
use zenoh_bridge::protocol::{self, encode, MsgType, RESET_HAS_MASK};
use zenoh_bridge::{Client, ErrorCode, Limits, RemoteEnv, ServerOptions};

/// The error code of the reply to `bytes` on `key`: sent tagged with the token of `r` (a
/// session request), or untagged by `c` (server requests, requests without a tag).
fn code_of(c: &Client, r: Option<&mut RemoteEnv>, key: &str, bytes: Vec<u8>) -> ErrorCode {
    let id = protocol::peek_request_id(&bytes);
    let reply = match r {
        Some(r) => r.send_raw(key, bytes).expect("a reply"),
        None => c.request(key, bytes).expect("a reply").0,
    };
    let f = protocol::decode_frame(&reply, usize::MAX).expect("a well-formed reply");
    assert_eq!(f.header.request_id, id, "the error echoes the request id");
    protocol::reply_error(&f).expect("an error reply").code
}

#[test]
fn every_malformed_request_gets_its_error_and_changes_nothing() {
    use ErrorCode::*;
    let port = free_port();
    let options = ServerOptions {
        limits: Limits {
            max_request_bytes: 256 << 10,
            ..Limits::default()
        },
        ..ServerOptions::default()
    };
    let server = start_server(port, "malf", options);
    let c = client(port);
    let cfg = json!({"time_limit": 0.05, "action_mode": "residual", "threads": 1});
    let n = 3;
    let mut r = c.open("malf", n, 8, cfg.clone()).unwrap();
    let mut env = local(&cfg, n, 8);
    r.reset(None, None).unwrap();
    env.reset(None, None).unwrap();
    for k in 0..10 {
        let a = actions(k, n, 0);
        r.step(&a).unwrap();
        env.step(&a).unwrap();
    }
    let before = r.snapshot().unwrap();
    let id = r.next_request_id();
    let step = r.key(MsgType::Step);
    let reset = r.key(MsgType::Reset);
    let restore = r.key(MsgType::Restore);
    let base = "clutch/malf";
    let good = protocol::encode_step(id, &[0.0; 3]);
    let with = |f: &dyn Fn(&mut Vec<u8>)| {
        let mut b = good.clone();
        f(&mut b);
        b
    };
    let cases: Vec<(&str, String, Vec<u8>, ErrorCode)> = vec![
        ("empty payload", step.clone(), vec![], Truncated),
        (
            "shorter than the header",
            step.clone(),
            good[..31].to_vec(),
            Truncated,
        ),
        (
            "body cut",
            step.clone(),
            good[..good.len() - 2].to_vec(),
            Truncated,
        ),
        (
            "trailing byte",
            step.clone(),
            with(&|b| b.push(0)),
            Malformed,
        ),
        ("bad magic", step.clone(), with(&|b| b[0] = b'X'), Malformed),
        (
            "version 1",
            step.clone(),
            with(&|b| b[4] = 1),
            UnsupportedVersion,
        ),
        (
            "version 2",
            step.clone(),
            with(&|b| b[4] = 2),
            UnsupportedVersion,
        ),
        (
            "version 4",
            step.clone(),
            with(&|b| b[4] = 4),
            UnsupportedVersion,
        ),
        (
            "unknown type",
            step.clone(),
            with(&|b| b[6] = 0x42),
            UnknownType,
        ),
        (
            "reply type",
            step.clone(),
            with(&|b| b[6] = 0x83),
            UnknownType,
        ),
        (
            "unknown flags",
            step.clone(),
            with(&|b| b[7] = 0x80),
            Malformed,
        ),
        ("n disagrees", step.clone(), with(&|b| b[16] = 2), Malformed),
        (
            "declared oversize",
            step.clone(),
            with(&|b| b[28..32].copy_from_slice(&u32::MAX.to_le_bytes())),
            Oversized,
        ),
        (
            // Over the limit, within Zenoh's transport slack: answered by the server.
            "oversized",
            step.clone(),
            protocol::encode_step(id, &vec![0.0; 70_000]),
            Oversized,
        ),
        (
            "type and key disagree",
            reset.clone(),
            good.clone(),
            Malformed,
        ),
        (
            "wrong number of actions",
            step.clone(),
            protocol::encode_step(id, &[0.0; 4]),
            InvalidArgument,
        ),
        (
            "NaN action",
            step.clone(),
            protocol::encode_step(id, &[0.0, f32::NAN, 0.0]),
            InvalidArgument,
        ),
        (
            "the last id with other content",
            step.clone(),
            protocol::encode_step(id - 1, &[0.5; 3]),
            OutOfOrder,
        ),
        (
            "request id 0",
            step.clone(),
            protocol::encode_step(0, &[0.0; 3]),
            OutOfOrder,
        ),
        (
            "old request id",
            step.clone(),
            protocol::encode_step(id - 3, &[0.0; 3]),
            OutOfOrder,
        ),
        (
            "mask of the wrong size",
            reset.clone(),
            protocol::encode_reset(id, None, Some(&[true])),
            InvalidArgument,
        ),
        (
            "mask byte 2",
            reset.clone(),
            encode(MsgType::Reset, RESET_HAS_MASK, id, 3, 0, &[0, 2, 1], &[]),
            Malformed,
        ),
        (
            "reset JSON",
            reset.clone(),
            encode(MsgType::Reset, 0, id, 0, 0, &[], b"{\"sead\":1}"),
            Malformed,
        ),
        (
            "reset JSON not UTF-8",
            reset.clone(),
            encode(MsgType::Reset, 0, id, 0, 0, &[], &[0xc3, 0x28]),
            Malformed,
        ),
        (
            "snapshot garbage",
            restore.clone(),
            protocol::encode_restore(id, "{\"config\":[]}"),
            InvalidArgument,
        ),
        (
            "snapshot not JSON",
            restore.clone(),
            protocol::encode_restore(id, "]"),
            InvalidArgument,
        ),
        (
            "unknown session op",
            format!("{base}/{}/fly", r.id()),
            good.clone(),
            UnknownType,
        ),
        (
            "unknown server op",
            format!("{base}/fly"),
            good.clone(),
            UnknownType,
        ),
        (
            "too many chunks",
            format!("{step}/more"),
            good.clone(),
            UnknownType,
        ),
        (
            "unknown session",
            format!("{base}/ffffffffffffffff/step"),
            good.clone(),
            UnknownSession,
        ),
        (
            "open on a session key",
            format!("{base}/{}/open", r.id()),
            good.clone(),
            UnknownType,
        ),
        (
            "open: bad JSON",
            format!("{base}/open"),
            encode(MsgType::Open, 0, 1, 0, 0, &[], b"{num_envs"),
            Malformed,
        ),
        (
            "open: no num_envs",
            format!("{base}/open"),
            encode(MsgType::Open, 0, 1, 0, 0, &[], b"{}"),
            Malformed,
        ),
        (
            "open: bad option",
            format!("{base}/open"),
            encode(
                MsgType::Open,
                0,
                1,
                0,
                0,
                &[],
                br#"{"num_envs":1,"config":{"control_period":5}}"#,
            ),
            InvalidArgument,
        ),
        (
            "open: step body",
            format!("{base}/open"),
            good.clone(),
            Malformed,
        ),
        (
            "info with a body",
            format!("{base}/info"),
            encode(MsgType::Info, 0, 1, 0, 0, &[], b"{}"),
            Malformed,
        ),
    ];
    let session_prefix = format!("{base}/{}/", r.id());
    let server_key = |k: &str| !k.starts_with(&session_prefix);
    for (what, key, bytes, want) in cases {
        let session = (!server_key(&key)).then_some(&mut r);
        assert_eq!(code_of(&c, session, &key, bytes), want, "{what}");
    }
    // Without the session's tag, or with a wrong one: the error of an unknown session.
    assert_eq!(code_of(&c, None, &step, good.clone()), UnknownSession);
    let forged = c
        .send(&step, good.clone(), Some(vec![0; 32]))
        .unwrap()
        .wait_for(|_| true)
        .unwrap()
        .0;
    let f = protocol::decode_frame(&forged, usize::MAX).unwrap();
    assert_eq!(protocol::reply_error(&f).unwrap().code, UnknownSession);
    // A snapshot of a session of other options does not fit.
    let mut other = c.open("malf", n, 8, json!({"time_limit": 0.2})).unwrap();
    let foreign = other.snapshot().unwrap();
    assert_eq!(
        code_of(
            &c,
            Some(&mut r),
            &restore,
            protocol::encode_restore(id, &foreign)
        ),
        InvalidArgument
    );
    other.close().unwrap();
    // Wildcards address no session (answered as a Zenoh error reply).
    assert_eq!(
        code_of(&c, None, &format!("{base}/*/step"), good.clone()),
        UnknownSession
    );
    // Random bytes, bounded.
    let mut g = 0x1234_5678_9abc_def0u64;
    for round in 0..300 {
        g ^= g << 13;
        g ^= g >> 7;
        g ^= g << 17;
        let len = (g % 80) as usize;
        let mut bytes: Vec<u8> = (0..len).map(|i| (g >> (i % 56)) as u8).collect();
        if round % 2 == 0 && bytes.len() >= 7 {
            bytes[..4].copy_from_slice(b"CLZB");
            bytes[4] = 2;
            bytes[5] = 0;
        }
        let reply = r.send_raw(&step, bytes).expect("a reply");
        let f = protocol::decode_frame(&reply, usize::MAX).unwrap();
        assert!(
            protocol::reply_error(&f).is_some(),
            "random request {round}"
        );
    }
    // Nothing changed: same state, same id, same continuation.
    assert_eq!(r.next_request_id(), id);
    assert_eq!(r.snapshot().unwrap(), before);
    for k in 10..80 {
        let a = actions(k, n, 0);
        let out = r.step(&a).unwrap();
        env.step(&a).unwrap();
        assert_same_step(&out, &env, &format!("step {k} after the bad requests"));
    }
    assert_eq!(c.info("malf").unwrap()["sessions"], 1);
    assert_eq!(server.session_count(), 1);
}
