//! The Zenoh side of the server: its declarations (queryable, liveliness token), routing of
//! each query by key and operation, the server requests (open, info) with their limits, the
//! session table and the reaping of idle sessions.

use super::answer::{self, send_error};
use super::session::{self, Job, SessionWorker};
use super::{check_prefix, lock, valid_chunk, Limits, ServerError, ServerOptions};
use crate::protocol::{self, ErrorCode, MsgType, ProtoError, Request, SessionKey};
use std::collections::HashMap;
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

/// What the server's threads share.
pub(super) struct Shared {
    id: String,
    base: String,
    pub(super) limits: Limits,
    started: Instant,
    /// The session table: id to where its requests run.
    pub(super) sessions: Mutex<HashMap<String, SessionHandle>>,
    stop: AtomicBool,
    /// Steps served and the time spent in `VecEnv::step` for them [ns] (for `info`).
    pub(super) steps: AtomicU64,
    pub(super) step_nanos: AtomicU64,
    /// Keyed hash of the requests (retransmission check), keys random per server.
    pub(super) hasher: std::collections::hash_map::RandomState,
}

impl Shared {
    fn now_ms(&self) -> u64 {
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
    tx: SyncSender<Job>,
    /// The key of the session's token: its requests must carry its tag.
    key: SessionKey,
    last_active: Arc<AtomicU64>,
    /// The client's id from the open request (`None`: anonymous), for the per-client quota.
    client: Option<String>,
}

impl SessionHandle {
    fn stop(self, why: &'static str) {
        let _ = self.tx.try_send(Job::Stop(why));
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
        });
        // Client liveliness: a session whose client token disappears is closed (the reaper
        // confirms first that no such token remains).
        let (gone_tx, gone_rx) = mpsc::channel::<String>();
        let client_watch = {
            let base = base.clone();
            session
                .liveliness()
                .declare_subscriber(format!("{base}/*/client"))
                .callback(move |s| {
                    if s.kind() == SampleKind::Delete {
                        if let Some(sid) = s
                            .key_expr()
                            .as_str()
                            .strip_prefix(&format!("{base}/"))
                            .and_then(|r| r.strip_suffix("/client"))
                        {
                            let _ = gone_tx.send(sid.to_string());
                        }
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
                    .spawn(move || control_loop(shared, ctl_rx))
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

/// The queryable's callback: routes by key, never blocks.
fn route(shared: &Arc<Shared>, ctl: &SyncSender<(MsgType, Query)>, query: Query) {
    let key = query.key_expr().as_str().to_owned();
    // The header's first 16 bytes, for the request id an error reply echoes.
    let head: Vec<u8> = query
        .payload()
        .map(|p| p.to_bytes().iter().take(16).copied().collect())
        .unwrap_or_default();
    let len = query.payload().map_or(0, |p| p.len());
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
                &unknown(format!("unknown server operation `{op}` (open, info)")),
                None,
            ),
        },
        [sid, op] => {
            let Some(t) = MsgType::from_op(op).filter(|t| !t.is_server_op()) else {
                return send_error(
                    &query,
                    &head,
                    &unknown(format!(
                        "unknown session operation `{op}` \
                         (reset, step, spec, snapshot, restore, close)"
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
            let target = lock(&shared.sessions)
                .get(*sid)
                .map(|h| (h.key.clone(), h.tx.clone(), h.last_active.clone()));
            let tag = query.attachment().map(|a| a.to_bytes().into_owned());
            let authentic = target.filter(|(k, _, _)| {
                tag.as_deref()
                    .is_some_and(|t| k.verify_request(&key, &bytes, t))
            });
            let Some((skey, tx, last_active)) = authentic else {
                return send_error(&query, &bytes, &unknown_session(), None);
            };
            last_active.store(shared.now_ms(), Ordering::Relaxed);
            match tx.try_send(Job::Request(t, query, bytes)) {
                Ok(()) => {}
                Err(TrySendError::Full(Job::Request(_, q, b))) => send_error(
                    &q,
                    &b,
                    &ProtoError::new(
                        ErrorCode::Busy,
                        format!(
                            "session `{sid}` has {} requests queued",
                            shared.limits.queue_depth
                        ),
                    ),
                    Some(&skey),
                ),
                Err(TrySendError::Disconnected(Job::Request(_, q, b))) => {
                    send_error(&q, &b, &unknown_session(), Some(&skey))
                }
                Err(_) => {}
            }
        }
        _ => send_error(
            &query,
            &head,
            &unknown(format!(
                "`{key}`: keys are {base}/{{open,info}} and {base}/<session>/<operation>",
                base = shared.base
            )),
            None,
        ),
    }
}

/// The control thread: the server requests, in arrival order.
fn control_loop(shared: Arc<Shared>, rx: Receiver<(MsgType, Query)>) {
    // Polls, so that it ends on `stop` even while the queryable still holds its sender.
    while !shared.stop.load(Ordering::SeqCst) {
        let (op, query) = match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(job) => job,
            Err(mpsc::RecvTimeoutError::Timeout) => continue,
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        };
        let bytes = answer::payload(&query);
        answer::reply(&query, &bytes, server_request(&shared, op, &bytes));
    }
}

fn server_request(shared: &Arc<Shared>, op: MsgType, bytes: &[u8]) -> Result<Vec<u8>, ProtoError> {
    let (h, req) = answer::decode(op, bytes, shared.limits.max_request_bytes)?;
    let l = &shared.limits;
    match req {
        Request::Info => {
            let json = serde_json::json!({
                "protocol_version": protocol::VERSION,
                "server": shared.id,
                "base_key": shared.base,
                "version": env!("CARGO_PKG_VERSION"),
                "sessions": lock(&shared.sessions).len(),
                "max_sessions": l.max_sessions,
                "max_envs": l.max_envs,
                "max_request_bytes": l.max_request_bytes,
                "max_sessions_per_client": l.max_sessions_per_client,
                "session_timeout": l.session_timeout.map(|t| t.as_secs_f64()),
                "steps": shared.steps.load(Ordering::Relaxed),
                "stepping_seconds": shared.step_nanos.load(Ordering::Relaxed) as f64 * 1e-9,
            });
            Ok(protocol::encode_json_reply(
                MsgType::InfoOk,
                h.request_id,
                json.to_string().as_bytes(),
            ))
        }
        Request::Open(open) => {
            let (open_now, of_client) = {
                let sessions = lock(&shared.sessions);
                let mine = sessions
                    .values()
                    .filter(|h| h.client == open.client)
                    .count();
                (sessions.len(), mine)
            };
            if open_now >= l.max_sessions {
                return Err(ProtoError::new(
                    ErrorCode::LimitExceeded,
                    format!(
                        "the server holds its maximum of {} sessions",
                        l.max_sessions
                    ),
                ));
            }
            if of_client >= l.max_sessions_per_client {
                return Err(ProtoError::new(
                    ErrorCode::LimitExceeded,
                    format!(
                        "this client holds its maximum of {} sessions (--max-sessions-per-client)",
                        l.max_sessions_per_client
                    ),
                ));
            }
            if open.num_envs > l.max_envs as u64 {
                return Err(ProtoError::new(
                    ErrorCode::LimitExceeded,
                    format!(
                        "num_envs = {} exceeds the server's maximum of {} per session",
                        open.num_envs, l.max_envs
                    ),
                ));
            }
            let env = session::open_env(&open)?;
            let n = env.num_envs();
            let sid = {
                let sessions = lock(&shared.sessions);
                loop {
                    let s = format!("{:016x}", rand::random::<u64>());
                    if !sessions.contains_key(&s) {
                        break s;
                    }
                }
            };
            let spec = protocol::spec_json(&shared.id, &sid, &env, open.seed);
            let (token, key) = SessionKey::generate().ok_or_else(|| {
                ProtoError::new(ErrorCode::Internal, "no random numbers for a session token")
            })?;
            // The request limit too: clients refuse a larger request themselves, since
            // Zenoh drops one over the transport limit without any reply.
            let reply = serde_json::json!({
                "session": sid,
                "token": token,
                "spec": spec,
                "max_request_bytes": l.max_request_bytes,
            });
            let last_active = Arc::new(AtomicU64::new(shared.now_ms()));
            let worker = SessionWorker::new(shared.clone(), sid.clone(), key.clone(), &spec, env);
            let (tx, rx) = mpsc::sync_channel(l.queue_depth);
            std::thread::Builder::new()
                .name(format!("clutch-session-{sid}"))
                .spawn(move || worker.run(rx))
                .map_err(|e| ProtoError::new(ErrorCode::Internal, e.to_string()))?;
            let handle = SessionHandle {
                tx,
                key,
                last_active,
                client: open.client.clone(),
            };
            lock(&shared.sessions).insert(sid.clone(), handle);
            info!(session = %sid, num_envs = n, seed = open.seed, "session opened");
            Ok(protocol::encode_json_reply(
                MsgType::OpenOk,
                h.request_id,
                reply.to_string().as_bytes(),
            ))
        }
        _ => Err(ProtoError::new(
            ErrorCode::UnknownType,
            "not a server request",
        )),
    }
}

/// The reaper thread: closes the sessions idle for longer than the timeout, and those whose
/// client's liveliness token disappeared (confirmed with a liveliness query, so that a
/// token declared and withdrawn by someone else does not close a session).
fn reaper_loop(shared: Arc<Shared>, z: zenoh::Session, gone: Receiver<String>) {
    let mut last_check = Instant::now();
    while !shared.stop.load(Ordering::SeqCst) {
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
                    let h = lock(&shared.sessions).remove(&sid);
                    if let Some(h) = h {
                        info!(session = %sid, "closing the session of a client gone");
                        h.stop("client gone");
                    }
                }
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                std::thread::sleep(Duration::from_millis(100))
            }
        }
        let Some(timeout) = shared.limits.session_timeout else {
            continue;
        };
        if last_check.elapsed() < Duration::from_secs(1).min(timeout) {
            continue;
        }
        last_check = Instant::now();
        let now = shared.now_ms();
        let limit = timeout.as_millis() as u64;
        let idle: Vec<(String, SessionHandle)> = {
            let mut sessions = lock(&shared.sessions);
            let ids: Vec<String> = sessions
                .iter()
                .filter(|(_, h)| now.saturating_sub(h.last_active.load(Ordering::Relaxed)) > limit)
                .map(|(k, _)| k.clone())
                .collect();
            ids.into_iter()
                .filter_map(|k| sessions.remove(&k).map(|h| (k, h)))
                .collect()
        };
        for (sid, h) in idle {
            info!(session = %sid, "closing idle session");
            h.stop("idle timeout");
        }
    }
}
