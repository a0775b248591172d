//! Requests over the size limit: Zenoh's transport drops a message over the limit (plus
//! the slack for Zenoh's framing) before it is buffered whole, so the server's memory stays
//! bounded; the reference client refuses such a request itself with a named error
//! (`oversized`) instead of waiting for a reply that cannot come.

use crate::common::*;
use std::time::Duration;
use zenoh_bridge::client::{client_config, Client, ClientError};
use zenoh_bridge::protocol::{self, ErrorCode, MsgType};

/// Bytes received on the loopback interface so far (all processes: `/proc/net/dev`).
fn loopback_bytes() -> u64 {
    let dev = std::fs::read_to_string("/proc/net/dev").expect("/proc/net/dev");
    dev.lines()
        .find_map(|l| l.trim_start().strip_prefix("lo:"))
        .and_then(|v| v.split_whitespace().next()?.parse().ok())
        .expect("the lo interface")
}

#[test]
fn a_1_gib_request_is_refused_and_the_server_memory_stays_bounded() {
    let limit: usize = 4 << 20;
    let (server, _c, mut env) = limited_server("big", limit);
    let pid = server.0.id();
    let ep = server.1.clone();
    let idle = status_bytes(pid, "VmRSS");
    // The reference client refuses a request over the server's limit before sending it.
    let huge = "x".repeat(limit + 1);
    let e = env.restore(&huge).unwrap_err();
    assert!(
        matches!(e, ClientError::Oversized { .. }) && e.code() == Some(ErrorCode::Oversized),
        "{e}"
    );
    assert!(e.to_string().contains("max-request-bytes"), "{e}");
    drop(huge);
    // A raw 1 GiB request (zero pages: the client's memory stays small too): Zenoh's transport
    // drops it fragment by fragment; no reply comes, the query times out.
    let raw = Client::new(client_config(&[&ep]), "clutch", Duration::from_secs(5)).unwrap();
    let payload = vec![0u8; 1 << 30];
    let key = env.key(MsgType::Step);
    let lo_before = loopback_bytes();
    let t = std::time::Instant::now();
    let r = raw.send(&key, payload, None).unwrap().wait_for(|_| true);
    assert!(matches!(r, Err(ClientError::Timeout { .. })), "{r:?}");
    // A request behind it on the same link is answered once the 1 GiB has gone through.
    let info = raw
        .clone()
        .with_timeout(Duration::from_secs(120))
        .info("big")
        .unwrap();
    println!(
        "1 GiB sent and dropped in {:.1} s",
        t.elapsed().as_secs_f64()
    );
    assert_eq!(info["max_request_bytes"], limit);
    // ... and it did go over the wire (at least 1 GiB more on loopback).
    let sent = loopback_bytes() - lo_before;
    assert!(sent > 1 << 30, "only {sent} bytes went over loopback");
    let peak = status_bytes(pid, "VmHWM");
    let rss = status_bytes(pid, "VmRSS");
    let bound = 2 * idle + limit as u64;
    println!(
        "server idle RSS {} MiB, after 1 GiB: RSS {} MiB, peak {} MiB, bound {} MiB",
        idle >> 20,
        rss >> 20,
        peak >> 20,
        bound >> 20
    );
    assert!(
        peak < bound,
        "peak RSS {peak} over 2 × idle {idle} + {limit}"
    );
    // The server and its link still serve: a request just over the limit (within Zenoh's
    // slack) is answered with `oversized`, and the session steps on.
    let over = protocol::encode_step(env.next_request_id(), &vec![0.0; limit / 4 + 16]);
    let reply = env.send_raw(&key, over).unwrap();
    let f = protocol::decode_frame(&reply, usize::MAX).unwrap();
    assert_eq!(
        protocol::reply_error(&f).unwrap().code,
        ErrorCode::Oversized
    );
    env.step(&[0.5, 0.5]).unwrap();
    env.close().unwrap();
}
