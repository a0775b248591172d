//! What the server's threads share: the session table ([`Shared`]) and what an entry hands
//! its session's worker (its [`Job`] queue and the [`Seq`] of its requests). Below `routing`
//! (which fills the table) and `session` (whose workers answer from it).

use super::{lock, Limits};
use crate::protocol::{MsgType, SessionKey};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64};
use std::sync::mpsc::SyncSender;
use std::sync::{Arc, Mutex};
use std::time::Instant;
use zenoh::query::Query;

/// What the server's threads share.
pub(super) struct Shared {
    pub(super) id: String,
    pub(super) base: String,
    pub(super) limits: Limits,
    pub(super) started: Instant,
    /// The session table: id to where its requests run.
    pub(super) sessions: Mutex<HashMap<String, SessionHandle>>,
    pub(super) stop: AtomicBool,
    /// Steps served and the time spent in `VecEnv::step` for them [ns] (for `info`).
    pub(super) steps: AtomicU64,
    pub(super) step_nanos: AtomicU64,
    /// Keyed hash of the requests (retransmission check), keys random per server.
    pub(super) hasher: std::collections::hash_map::RandomState,
    /// The last open counter of each client key (replayed opens are refused).
    pub(super) clients: Mutex<HashMap<String, u64>>,
    /// Bytes of requests received since the allocator last gave memory back.
    pub(super) received: AtomicU64,
}

impl Shared {
    pub(super) fn now_ms(&self) -> u64 {
        self.started.elapsed().as_millis() as u64
    }

    /// Removes session `sid` from the table.
    pub(super) fn remove_session(&self, sid: &str) {
        lock(&self.sessions).remove(sid);
    }
}

/// An entry of the session table.
pub(super) struct SessionHandle {
    /// The session's worker thread.
    pub(super) tx: SyncSender<Job>,
    /// The key of the session's token: its requests must carry its tag.
    pub(super) key: SessionKey,
    pub(super) last_active: Arc<AtomicU64>,
    /// The client's key from the (signed) open request (`None`: anonymous), for the
    /// per-client quota.
    pub(super) client: Option<String>,
    /// The sequence of the session's requests, shared with its worker.
    pub(super) seq: Arc<Mutex<Seq>>,
    /// Whether the client's liveliness token `…/<session>/client` has appeared.
    pub(super) claimed: Arc<AtomicBool>,
    /// When the session opened [ms since the server started].
    pub(super) opened_ms: u64,
}

impl SessionHandle {
    pub(super) fn stop(self, why: &'static str) {
        let _ = self.tx.try_send(Job::Stop(why));
    }
}

/// What a session's worker thread receives.
pub(super) enum Job {
    /// An authenticated request on the key of an operation, with its payload and its
    /// transmission counter.
    Request(MsgType, Query, Vec<u8>, u64),
    /// Stop (server shutdown, idle timeout, client gone, never claimed).
    Stop(&'static str),
}

/// The last executed request of a session: its id, a keyed hash of its bytes, its reply.
pub(super) struct Last {
    pub(super) id: u64,
    pub(super) hash: u64,
    pub(super) reply: Vec<u8>,
}

/// What the queryable's callback and a session's worker share of the session's sequence
/// (PROTOCOL.md § Ordering): the callback refuses replayed transmissions and answers a
/// retry of the last executed request from its reply, both without taking a queue slot.
#[derive(Default)]
pub(super) struct Seq {
    /// The largest transmission counter accepted.
    pub(super) counter: u64,
    /// The last executed request, published by the worker.
    pub(super) last: Option<Arc<Last>>,
}
