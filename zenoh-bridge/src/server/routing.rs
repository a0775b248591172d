//! The Zenoh side of the server: its declarations (queryable, liveliness token), routing of
//! each query by key and operation (the server requests to the control thread, `control`,
//! the session requests to their session's worker) and the reaping of idle sessions.

use super::answer::{self, send_error};
use super::control;
use super::shared::{Job, SessionHandle, Shared};
use super::{check_prefix, lock, valid_chunk, ServerError, ServerOptions};
use crate::protocol::{self, ErrorCode, MsgType, ProtoError};
use std::collections::HashMap;
use std::hash::BuildHasher;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tracing::info;
use zenoh::query::{Query, Queryable};
use zenoh::sample::SampleKind;
use zenoh::Wait;

/// Bytes above `max_request_bytes` Zenoh's transport still reassembles \[bytes\].
pub const TRANSPORT_SLACK: usize = 64 << 10;

fn zerr(e: impl std::fmt::Display) -> ServerError {
    ServerError::Zenoh(e.to_string())
}

/// A running server. Dropping it (or [`Server::shutdown`]) closes every session.
pub struct Server {
    shared: Arc<Shared>,
    session: zenoh::Session,
    queryable: Option<Queryable<()>>,
    token: Option<zenoh::liveliness::LivelinessToken>,
    client_watch: Option<zenoh::pubsub::Subscriber<()>>,
    threads: Vec<JoinHandle<()>>,
}

impl std::fmt::Debug for Server {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Server")
            .field("id", &self.shared.id)
            .finish()
    }
}

impl Server {
    /// Opens a Zenoh session with `config` and starts serving. The embedded default
    /// configuration is [`default_zenoh_config`](super::default_zenoh_config).
    pub fn start(mut config: zenoh::Config, options: ServerOptions) -> Result<Self, ServerError> {
        check_prefix(&options.prefix).map_err(|e| ServerError::Option("prefix", e))?;
        if let Some(name) = &options.name {
            if !valid_chunk(name) {
                return Err(ServerError::Option(
                    "name",
                    format!("`{name}`: letters, digits, `-`, `_`, `.`"),
                ));
            }
        }
        let l = &options.limits;
        if l.max_sessions == 0
            || l.max_envs == 0
            || l.queue_depth == 0
            || l.max_sessions_per_client == 0
        {
            return Err(ServerError::Option(
                "limits",
                "max sessions, max envs, max sessions per client and queue depth must be at least 1"
                    .into(),
            ));
        }
        if l.max_request_bytes < protocol::HEADER_LEN {
            return Err(ServerError::Option(
                "max_request_bytes",
                format!("must be at least {}", protocol::HEADER_LEN),
            ));
        }
        // Zenoh's own limit: a larger message is dropped by the transport before it is
        // reassembled, instead of being buffered whole (the slack holds a query's key and
        // Zenoh's framing, so that requests slightly over the limit get an `oversized` reply).
        let transport_max = l.max_request_bytes.saturating_add(TRANSPORT_SLACK);
        config
            .insert_json5(
                "transport/link/rx/max_message_size",
                &transport_max.to_string(),
            )
            .map_err(zerr)?;
        // Unix-domain sockets (the default deployment): in a directory only this user may
        // enter, created if missing; another user's or an open directory is refused.
        for ep in crate::local::config_endpoints(&config, "listen/endpoints") {
            crate::local::prepare_listen(&ep)
                .map_err(|e| ServerError::Option("listen", e.to_string()))?;
        }
        let session = zenoh::open(config).wait().map_err(zerr)?;
        let id = options
            .name
            .clone()
            .unwrap_or_else(|| session.zid().to_string());
        let base = format!("{}/{}", options.prefix, id);
        let shared = Arc::new(Shared {
            id,
            base: base.clone(),
            limits: options.limits.clone(),
            started: Instant::now(),
            sessions: Mutex::new(HashMap::new()),
            stop: AtomicBool::new(false),
            steps: AtomicU64::new(0),
            step_nanos: AtomicU64::new(0),
            hasher: Default::default(),
            clients: Mutex::new(HashMap::new()),
            received: AtomicU64::new(0),
        });
        // Client liveliness: a session is claimed when its client token appears (the reaper
        // closes sessions never claimed within the claim timeout) and closed when the token
        // disappears (the reaper confirms first that no such token remains).
        let (gone_tx, gone_rx) = mpsc::channel::<String>();
        let client_watch = {
            let base = base.clone();
            let shared = shared.clone();
            session
                .liveliness()
                .declare_subscriber(format!("{base}/*/client"))
                .callback(move |s| {
                    let Some(sid) = s
                        .key_expr()
                        .as_str()
                        .strip_prefix(&format!("{base}/"))
                        .and_then(|r| r.strip_suffix("/client"))
                    else {
                        return;
                    };
                    if s.kind() == SampleKind::Delete {
                        let _ = gone_tx.send(sid.to_string());
                    } else if let Some(h) = lock(&shared.sessions).get(sid) {
                        h.claimed.store(true, Ordering::SeqCst);
                    }
                })
                .wait()
                .map_err(zerr)?
        };
        let (ctl_tx, ctl_rx) = mpsc::sync_channel::<(MsgType, Query)>(64);
        let mut threads = Vec::new();
        {
            let shared = shared.clone();
            threads.push(
                std::thread::Builder::new()
                    .name("clutch-control".into())
                    .spawn(move || control::run(shared, ctl_rx))
                    .map_err(zerr)?,
            );
        }
        {
            let shared = shared.clone();
            let z = session.clone();
            threads.push(
                std::thread::Builder::new()
                    .name("clutch-reaper".into())
                    .spawn(move || reaper_loop(shared, z, gone_rx))
                    .map_err(zerr)?,
            );
        }
        let route_shared = shared.clone();
        let queryable = session
            .declare_queryable(format!("{base}/**"))
            .callback(move |query| route(&route_shared, &ctl_tx, query))
            .wait()
            .map_err(zerr)?;
        let token = session
            .liveliness()
            .declare_token(format!("{base}/alive"))
            .wait()
            .map_err(zerr)?;
        info!(server = %shared.id, keys = %format!("{base}/**"), "serving");
        Ok(Self {
            shared,
            session,
            queryable: Some(queryable),
            token: Some(token),
            client_watch: Some(client_watch),
            threads,
        })
    }

    /// The server's name in the keys.
    pub fn id(&self) -> &str {
        &self.shared.id
    }

    /// `<prefix>/<server>`.
    pub fn base_key(&self) -> &str {
        &self.shared.base
    }

    /// The Zenoh session (for tests and benchmarks that share it).
    pub fn zenoh_session(&self) -> &zenoh::Session {
        &self.session
    }

    /// Number of open sessions.
    pub fn session_count(&self) -> usize {
        lock(&self.shared.sessions).len()
    }

    /// Stops serving, closes every session and the Zenoh session.
    pub fn shutdown(mut self) {
        self.stop();
    }

    fn stop(&mut self) {
        if self.shared.stop.swap(true, Ordering::SeqCst) {
            return;
        }
        if let Some(t) = self.token.take() {
            let _ = t.undeclare().wait();
        }
        if let Some(q) = self.queryable.take() {
            let _ = q.undeclare().wait();
        }
        if let Some(w) = self.client_watch.take() {
            let _ = w.undeclare().wait();
        }
        let sessions: Vec<SessionHandle> = lock(&self.shared.sessions)
            .drain()
            .map(|(_, h)| h)
            .collect();
        for h in sessions {
            h.stop("server shutdown");
        }
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
        let _ = self.session.close().wait();
        info!(server = %self.shared.id, "stopped");
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The key chunks of the server's (`server`) or the sessions' operations, joined by `sep`:
/// what an unknown key's error lists.
fn ops(server: bool, sep: &str) -> String {
    MsgType::requests(server)
        .map(MsgType::op)
        .collect::<Vec<_>>()
        .join(sep)
}

/// The queryable's callback: routes by key, never blocks.
fn route(shared: &Arc<Shared>, ctl: &SyncSender<(MsgType, Query)>, query: Query) {
    let key = query.key_expr().as_str().to_owned();
    // The header's first 16 bytes, for the request id an error reply echoes.
    let head: Vec<u8> = query
        .payload()
        .map(|p| p.to_bytes().iter().take(16).copied().collect())
        .unwrap_or_default();
    let len = query.payload().map_or(0, |p| p.len());
    shared.received.fetch_add(len as u64, Ordering::Relaxed);
    let max = shared.limits.max_request_bytes;
    if len > max {
        // Refused before any copy or check of the payload.
        return send_error(
            &query,
            &head,
            &ProtoError::new(
                ErrorCode::Oversized,
                format!("message of {len} bytes exceeds the limit of {max}"),
            ),
            None,
        );
    }
    if key.contains(['*', '$']) {
        return send_error(
            &query,
            &head,
            &ProtoError::new(
                ErrorCode::UnknownSession,
                format!("`{key}`: wildcard keys are not served; address one session"),
            ),
            None,
        );
    }
    let rest = key
        .strip_prefix(shared.base.as_str())
        .and_then(|r| r.strip_prefix('/'))
        .unwrap_or("");
    let chunks: Vec<&str> = rest.split('/').collect();
    let unknown = |what: String| ProtoError::new(ErrorCode::UnknownType, what);
    match chunks.as_slice() {
        [op] => match MsgType::from_op(op).filter(|t| t.is_server_op()) {
            Some(t) => match ctl.try_send((t, query)) {
                Ok(()) => {}
                Err(TrySendError::Full((_, q))) => send_error(
                    &q,
                    &head,
                    &ProtoError::new(ErrorCode::Busy, "the server's open queue is full"),
                    None,
                ),
                Err(TrySendError::Disconnected((_, q))) => send_error(
                    &q,
                    &head,
                    &ProtoError::new(ErrorCode::Internal, "the server is stopping"),
                    None,
                ),
            },
            None => send_error(
                &query,
                &head,
                &unknown(format!(
                    "unknown server operation `{op}` ({})",
                    ops(true, ", ")
                )),
                None,
            ),
        },
        [sid, op] => {
            let Some(t) = MsgType::from_op(op).filter(|t| !t.is_server_op()) else {
                return send_error(
                    &query,
                    &head,
                    &unknown(format!(
                        "unknown session operation `{op}` ({})",
                        ops(false, ", ")
                    )),
                    None,
                );
            };
            let bytes = answer::payload(&query);
            // Unknown session and wrong tag: the same error, so that a sender learns nothing.
            let unknown_session = || {
                ProtoError::new(
                    ErrorCode::UnknownSession,
                    format!("no session `{sid}` on server `{}`", shared.id),
                )
            };
            let target = lock(&shared.sessions).get(*sid).map(|h| {
                (
                    h.key.clone(),
                    h.tx.clone(),
                    h.last_active.clone(),
                    h.seq.clone(),
                )
            });
            let attachment = query.attachment().map(|a| a.to_bytes().into_owned());
            let authentic = target.and_then(|t| {
                let counter = t.0.verify_request(&key, &bytes, attachment.as_deref()?)?;
                Some((t, counter))
            });
            let Some(((skey, tx, last_active, seq), counter)) = authentic else {
                return send_error(&query, &bytes, &unknown_session(), None);
            };
            let auth = Some((&skey, counter));
            // Replays and retries are answered here, without a queue slot: a replayed
            // transmission gets nothing but `replayed`, a retry of the last executed request
            // (a new transmission of the same bytes) that request's reply.
            let cached = {
                let mut seq = lock(&seq);
                if counter <= seq.counter {
                    None
                } else {
                    seq.counter = counter;
                    Some(seq.last.clone().filter(|last| {
                        protocol::peek_request_id(&bytes) == last.id
                            && shared.hasher.hash_one(&bytes) == last.hash
                    }))
                }
            };
            let Some(cached) = cached else {
                return send_error(
                    &query,
                    &bytes,
                    &ProtoError::new(
                        ErrorCode::Replayed,
                        "transmission counter not newer than the session's last: \
                         a replayed transmission is not served",
                    ),
                    auth,
                );
            };
            last_active.store(shared.now_ms(), Ordering::Relaxed);
            if let Some(last) = cached {
                return answer::send(&query, &last.reply, auth);
            }
            match tx.try_send(Job::Request(t, query, bytes, counter)) {
                Ok(()) => {}
                Err(TrySendError::Full(Job::Request(_, q, b, _))) => send_error(
                    &q,
                    &b,
                    &ProtoError::new(
                        ErrorCode::Busy,
                        format!(
                            "session `{sid}` has {} requests queued",
                            shared.limits.queue_depth
                        ),
                    ),
                    auth,
                ),
                Err(TrySendError::Disconnected(Job::Request(_, q, b, _))) => {
                    send_error(&q, &b, &unknown_session(), auth)
                }
                Err(_) => {}
            }
        }
        _ => send_error(
            &query,
            &head,
            &unknown(format!(
                "`{key}`: keys are {base}/{{{}}} and {base}/<session>/<operation>",
                ops(true, ","),
                base = shared.base
            )),
            None,
        ),
    }
}

/// Bytes of requests received after which the reaper hands the allocator's free memory back
/// to the operating system.
const TRIM_AFTER: u64 = 16 << 20;

/// Gives the allocator's free memory back to the operating system (glibc keeps the arenas
/// of Zenoh's threads otherwise: a flood of large requests would leave the server holding
/// gigabytes after it ended).
fn trim_heap() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: `malloc_trim` only returns free pages of the allocator's own arenas.
    unsafe {
        libc::malloc_trim(0);
    }
}

/// Stops and removes the sessions of `ids` (those still in the table), logging `why`.
fn close_sessions(shared: &Shared, ids: Vec<String>, why: &'static str) {
    let closed: Vec<(String, SessionHandle)> = {
        let mut sessions = lock(&shared.sessions);
        ids.into_iter()
            .filter_map(|k| sessions.remove(&k).map(|h| (k, h)))
            .collect()
    };
    for (sid, h) in closed {
        info!(session = %sid, "closing the session: {why}");
        h.stop(why);
    }
}

/// The reaper thread: closes the sessions idle for longer than the timeout, those never
/// claimed by their client's liveliness token within the claim timeout, and those whose
/// client's token disappeared (confirmed with a liveliness query, so that a token declared
/// and withdrawn by someone else does not close a session); gives memory back after large
/// requests.
fn reaper_loop(shared: Arc<Shared>, z: zenoh::Session, gone: Receiver<String>) {
    let mut last_check = Instant::now();
    while !shared.stop.load(Ordering::SeqCst) {
        let now = shared.now_ms();
        let claim = shared.limits.claim_timeout.as_millis() as u64;
        let unclaimed: Vec<String> = lock(&shared.sessions)
            .iter()
            .filter(|(_, h)| {
                !h.claimed.load(Ordering::SeqCst) && now.saturating_sub(h.opened_ms) > claim
            })
            .map(|(k, _)| k.clone())
            .collect();
        close_sessions(&shared, unclaimed, "never claimed by a client token");
        match gone.recv_timeout(Duration::from_millis(100)) {
            Ok(sid) => {
                let still_there = z
                    .liveliness()
                    .get(format!("{}/{sid}/client", shared.base))
                    .timeout(Duration::from_millis(500))
                    .wait()
                    .map(|r| r.iter().any(|reply| reply.result().is_ok()))
                    .unwrap_or(true);
                if !still_there {
                    close_sessions(&shared, vec![sid], "client gone");
                }
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                std::thread::sleep(Duration::from_millis(100))
            }
        }
        if last_check.elapsed() < Duration::from_secs(1) {
            continue;
        }
        last_check = Instant::now();
        if shared.received.load(Ordering::Relaxed) >= TRIM_AFTER {
            shared.received.store(0, Ordering::Relaxed);
            trim_heap();
        }
        let Some(timeout) = shared.limits.session_timeout else {
            continue;
        };
        let now = shared.now_ms();
        let limit = timeout.as_millis() as u64;
        let idle: Vec<String> = lock(&shared.sessions)
            .iter()
            .filter(|(_, h)| now.saturating_sub(h.last_active.load(Ordering::Relaxed)) > limit)
            .map(|(k, _)| k.clone())
            .collect();
        close_sessions(&shared, idle, "idle timeout");
    }
}
