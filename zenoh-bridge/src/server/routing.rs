//! The Zenoh side of the server: its declarations (queryable, liveliness token), routing of
//! each query by key and operation, the server requests (open, info) with their limits, the
//! session table and the reaping of idle sessions.

use super::answer::{self, send_error};
use super::session::{self, Job, SessionWorker};
use super::{check_prefix, lock, valid_chunk, Limits, ServerError, ServerOptions};
use crate::protocol::{self, ErrorCode, MsgType, ProtoError, Request};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tracing::info;
use zenoh::query::{Query, Queryable};
use zenoh::Wait;

fn zerr(e: impl std::fmt::Display) -> ServerError {
    ServerError::Zenoh(e.to_string())
}

/// A running server. Dropping it (or [`Server::shutdown`]) closes every session.
pub struct Server {
    shared: Arc<Shared>,
    session: zenoh::Session,
    queryable: Option<Queryable<()>>,
    token: Option<zenoh::liveliness::LivelinessToken>,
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
}

impl Shared {
    fn now_ms(&self) -> u64 {
        self.started.elapsed().as_millis() as u64
    }
}

/// An entry of the session table.
pub(super) struct SessionHandle {
    route: Route,
    last_active: Arc<AtomicU64>,
}

/// Where a session's requests run.
#[derive(Clone)]
enum Route {
    /// On the receiving thread, under the session's lock.
    Inline(Arc<Mutex<SessionWorker>>),
    /// Queued to the session's worker thread.
    Queue(SyncSender<Job>),
}

impl SessionHandle {
    fn stop(self, why: &'static str) {
        match self.route {
            Route::Inline(w) => lock(&w).close(),
            Route::Queue(tx) => {
                let _ = tx.try_send(Job::Stop(why));
            }
        }
    }
}

impl Server {
    /// Opens a Zenoh session with `config` and starts serving. The embedded default
    /// configuration is [`default_zenoh_config`](super::default_zenoh_config).
    pub fn start(config: zenoh::Config, options: ServerOptions) -> Result<Self, ServerError> {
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
        if l.max_sessions == 0 || l.max_envs == 0 || l.queue_depth == 0 {
            return Err(ServerError::Option(
                "limits",
                "max sessions, max envs and queue depth must be at least 1".into(),
            ));
        }
        if l.max_request_bytes < protocol::HEADER_LEN {
            return Err(ServerError::Option(
                "max_request_bytes",
                format!("must be at least {}", protocol::HEADER_LEN),
            ));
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
        });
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
            threads.push(
                std::thread::Builder::new()
                    .name("clutch-reaper".into())
                    .spawn(move || reaper_loop(shared))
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
    if key.contains(['*', '$']) {
        return send_error(
            &query,
            &ProtoError::new(
                ErrorCode::UnknownSession,
                format!("`{key}`: wildcard keys are not served; address one session"),
            ),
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
                    &ProtoError::new(ErrorCode::Busy, "the server's open queue is full"),
                ),
                Err(TrySendError::Disconnected((_, q))) => send_error(
                    &q,
                    &ProtoError::new(ErrorCode::Internal, "the server is stopping"),
                ),
            },
            None => send_error(
                &query,
                &unknown(format!("unknown server operation `{op}` (open, info)")),
            ),
        },
        [sid, op] => {
            let Some(t) = MsgType::from_op(op).filter(|t| !t.is_server_op()) else {
                return send_error(
                    &query,
                    &unknown(format!(
                        "unknown session operation `{op}` \
                         (reset, step, spec, snapshot, restore, close)"
                    )),
                );
            };
            let target = lock(&shared.sessions).get(*sid).map(|h| {
                h.last_active.store(shared.now_ms(), Ordering::Relaxed);
                h.route.clone()
            });
            let unknown_session = || {
                ProtoError::new(
                    ErrorCode::UnknownSession,
                    format!("no session `{sid}` on server `{}`", shared.id),
                )
            };
            match target {
                None => send_error(&query, &unknown_session()),
                Some(Route::Inline(worker)) => {
                    if lock(&worker).serve(t, &query) {
                        lock(&shared.sessions).remove(*sid);
                    }
                }
                Some(Route::Queue(tx)) => match tx.try_send(Job::Request(t, query)) {
                    Ok(()) => {}
                    Err(TrySendError::Full(Job::Request(_, q))) => send_error(
                        &q,
                        &ProtoError::new(
                            ErrorCode::Busy,
                            format!(
                                "session `{sid}` has {} requests queued",
                                shared.limits.queue_depth
                            ),
                        ),
                    ),
                    Err(TrySendError::Disconnected(Job::Request(_, q))) => {
                        send_error(&q, &unknown_session())
                    }
                    Err(_) => {}
                },
            }
        }
        _ => send_error(
            &query,
            &unknown(format!(
                "`{key}`: keys are {base}/{{open,info}} and {base}/<session>/<operation>",
                base = shared.base
            )),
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
        answer::reply(&query, server_request(&shared, op, &query));
    }
}

fn server_request(shared: &Arc<Shared>, op: MsgType, query: &Query) -> Result<Vec<u8>, ProtoError> {
    let (h, req) = answer::decode(op, query, shared.limits.max_request_bytes)?;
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
            let open_now = lock(&shared.sessions).len();
            if open_now >= l.max_sessions {
                return Err(ProtoError::new(
                    ErrorCode::LimitExceeded,
                    format!(
                        "the server holds its maximum of {} sessions",
                        l.max_sessions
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
            let reply = serde_json::json!({"session": sid, "spec": spec});
            let last_active = Arc::new(AtomicU64::new(shared.now_ms()));
            let worker = SessionWorker::new(shared.clone(), sid.clone(), &spec, env);
            let route = if n <= l.inline_max_envs {
                Route::Inline(Arc::new(Mutex::new(worker)))
            } else {
                let (tx, rx) = mpsc::sync_channel(l.queue_depth);
                std::thread::Builder::new()
                    .name(format!("clutch-session-{sid}"))
                    .spawn(move || worker.run(rx))
                    .map_err(|e| ProtoError::new(ErrorCode::Internal, e.to_string()))?;
                Route::Queue(tx)
            };
            lock(&shared.sessions).insert(sid.clone(), SessionHandle { route, last_active });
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

/// The reaper thread: closes the sessions idle for longer than the timeout.
fn reaper_loop(shared: Arc<Shared>) {
    let Some(timeout) = shared.limits.session_timeout else {
        while !shared.stop.load(Ordering::SeqCst) {
            std::thread::sleep(Duration::from_millis(100));
        }
        return;
    };
    let mut last_check = Instant::now();
    while !shared.stop.load(Ordering::SeqCst) {
        std::thread::sleep(Duration::from_millis(100));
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
