//! The server: environment sessions behind one Zenoh queryable.
//!
//! Keys (PROTOCOL.md § Keys), under `<prefix>/<server>`:
//! - `…/open`, `…/info`: server requests, served in order by one control thread;
//! - `…/<session>/{reset,step,spec,snapshot,restore,close}`: session requests, checked for
//!   the session's tag (PROTOCOL.md § Authentication) and queued to the session's own worker
//!   thread, so that each session's requests run in arrival order while sessions run in
//!   parallel, and no step ever runs on Zenoh's threads;
//! - liveliness token `…/alive` while the server runs; clients' tokens `…/<session>/client`
//!   watched, so that the sessions of a client gone are closed.
//!
//! The queryable's callback only routes by key and checks tags (it never blocks): every
//! decoding and every other check happens in the thread that owns the state it guards, and
//! any failure is answered with an error reply without touching that state.
//!
//! Modules: `routing` (the Zenoh declarations, routing by key and operation, reaping),
//! `control` (the server operations' thread: their answers, an open's limits, filling the
//! session table), `session` (one session's worker: its `VecEnv` and the answers to its
//! operations), `shared` (below them: the session table and what an entry hands its worker),
//! `answer` (decoding a query's request, sending replies). A new operation's handler is in
//! `session`, or in `control` for a server operation.

mod answer;
mod control;
mod routing;
mod session;
mod shared;

pub use routing::Server;

use std::sync::{Mutex, MutexGuard};
use std::time::Duration;

/// Limits of a server.
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    /// Open sessions at most.
    pub max_sessions: usize,
    /// Envs per session at most.
    pub max_envs: usize,
    /// Largest request accepted \[bytes\].
    pub max_request_bytes: usize,
    /// Sessions idle for longer are closed (`None`: never).
    pub session_timeout: Option<Duration>,
    /// Requests queued per session before `busy` errors.
    pub queue_depth: usize,
    /// Open sessions of one client at most (by the `client` key of its signed open
    /// requests; clients that give none share one count).
    pub max_sessions_per_client: usize,
    /// Sessions whose client liveliness token `…/<session>/client` has not appeared within
    /// this time after the open are closed (a client declares it right after the open).
    pub claim_timeout: Duration,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_sessions: 64,
            max_envs: 4096,
            max_request_bytes: 64 << 20,
            session_timeout: Some(Duration::from_secs(600)),
            queue_depth: 64,
            max_sessions_per_client: 16,
            claim_timeout: Duration::from_secs(5),
        }
    }
}

/// What a server serves, and where.
#[derive(Debug, Clone, PartialEq)]
pub struct ServerOptions {
    /// Key prefix (`clutch`): keys are `<prefix>/<server>/…`.
    pub prefix: String,
    /// Server name in the keys; `None`: the Zenoh session id.
    pub name: Option<String>,
    /// Limits.
    pub limits: Limits,
}

impl Default for ServerOptions {
    fn default() -> Self {
        Self {
            prefix: "clutch".into(),
            name: None,
            limits: Limits::default(),
        }
    }
}

/// Errors starting a server.
#[derive(Debug, thiserror::Error)]
pub enum ServerError {
    /// A bad option.
    #[error("invalid option `{0}`: {1}")]
    Option(&'static str, String),
    /// Zenoh failed.
    #[error("zenoh: {0}")]
    Zenoh(String),
}

/// Checks a key prefix: one or more chunks, no wildcards or special characters.
pub fn check_prefix(prefix: &str) -> Result<(), String> {
    if prefix.is_empty()
        || prefix.starts_with('/')
        || prefix.ends_with('/')
        || prefix.split('/').any(|c| !valid_chunk(c))
    {
        return Err(format!(
            "`{prefix}`: chunks of letters, digits, `-`, `_`, `.` separated by `/`"
        ));
    }
    Ok(())
}

/// Whether `c` is one key chunk without wildcards or special characters.
fn valid_chunk(c: &str) -> bool {
    !c.is_empty()
        && c.chars()
            .all(|ch| ch.is_ascii_alphanumeric() || matches!(ch, '-' | '_' | '.'))
}

/// The embedded default: a peer listening on the Unix-domain socket of the default local
/// deployment ([`crate::local::default_endpoint`]: a directory only this user may enter),
/// multicast scouting off (no router needed, nothing leaves the host).
pub fn default_zenoh_config() -> zenoh::Config {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"peer\"").expect("valid key");
    let listen = serde_json::to_string(&[crate::local::default_endpoint()]).expect("JSON");
    c.insert_json5("listen/endpoints", &listen)
        .expect("valid key");
    c.insert_json5("scouting/multicast/enabled", "false")
        .expect("valid key");
    c
}

/// Locks `m`, also after a panic of another holder (the state stays consistent: every
/// request checks before it changes anything).
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}
