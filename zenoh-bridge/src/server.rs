//! The server: environment sessions behind one Zenoh queryable.
//!
//! Keys (PROTOCOL.md § Keys), under `<prefix>/<server>`:
//! - `…/open`, `…/info`: server requests, served in order by one control thread;
//! - `…/<session>/{reset,step,spec,snapshot,restore,close}`: session requests, queued to the
//!   session's own worker thread, so that each session's requests run in arrival order while
//!   sessions run in parallel;
//! - liveliness token `…/alive` while the server runs.
//!
//! The queryable's callback only routes by key (it never blocks): every decoding and every
//! check happens in the thread that owns the state it guards, and any failure is answered
//! with an error reply without touching that state.

use crate::protocol::{self, ErrorCode, MsgType, ProtoError, Request, StepReplyParts};
use env_core::spec::{ACTION_HIGH, ACTION_LOW};
use env_core::{ActionMode, EnvConfig, EnvSnapshot, VecEnv};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tracing::{debug, info, warn};
use zenoh::query::{Query, Queryable};
use zenoh::Wait;

/// Limits of a server.
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    /// Open sessions at most.
    pub max_sessions: usize,
    /// Envs per session at most.
    pub max_envs: usize,
    /// Largest request accepted [bytes].
    pub max_request_bytes: usize,
    /// Sessions idle for longer are closed (`None`: never).
    pub session_timeout: Option<Duration>,
    /// Requests queued per session before `busy` errors.
    pub queue_depth: usize,
    /// Sessions of at most this many envs are stepped on Zenoh's receiving thread (no
    /// thread hop: the lowest latency); larger ones on a worker thread of their own, so that
    /// a long step does not hold Zenoh's thread.
    pub inline_max_envs: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_sessions: 64,
            max_envs: 4096,
            max_request_bytes: 64 << 20,
            session_timeout: Some(Duration::from_secs(600)),
            queue_depth: 64,
            inline_max_envs: 16,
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

fn zerr(e: impl std::fmt::Display) -> ServerError {
    ServerError::Zenoh(e.to_string())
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

fn valid_chunk(c: &str) -> bool {
    !c.is_empty()
        && c.chars()
            .all(|ch| ch.is_ascii_alphanumeric() || matches!(ch, '-' | '_' | '.'))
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

struct Shared {
    id: String,
    base: String,
    limits: Limits,
    started: Instant,
    sessions: Mutex<HashMap<String, SessionHandle>>,
    stop: AtomicBool,
    /// Steps served and the time spent in `VecEnv::step` for them [ns] (for `info`).
    steps: AtomicU64,
    step_nanos: AtomicU64,
}

struct SessionHandle {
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
            Route::Inline(w) => lock(&w).closed = true,
            Route::Queue(tx) => {
                let _ = tx.try_send(Job::Stop(why));
            }
        }
    }
}

enum Job {
    Request(MsgType, Query),
    Stop(&'static str),
}

impl Shared {
    fn now_ms(&self) -> u64 {
        self.started.elapsed().as_millis() as u64
    }
}

/// Sends `bytes` as the reply to `query`.
fn send(query: &Query, bytes: Vec<u8>) {
    let key = query.key_expr().clone();
    if let Err(e) = query.reply(key, bytes).wait() {
        warn!(key = %query.key_expr(), "cannot send reply: {e}");
    }
}

fn payload_id(query: &Query) -> u64 {
    query
        .payload()
        .map_or(0, |p| protocol::peek_request_id(&p.to_bytes()))
}

/// Answers `query` with an error.
fn send_error(query: &Query, e: &ProtoError) {
    debug!(key = %query.key_expr(), "error reply: {e}");
    let bytes = protocol::encode_error(payload_id(query), e);
    if query.key_expr().as_str().contains(['*', '$']) {
        // A reply cannot carry a wildcard key: send it as a Zenoh error reply.
        if let Err(e) = query.reply_err(bytes).wait() {
            warn!("cannot send error reply: {e}");
        }
    } else {
        send(query, bytes);
    }
}

impl Server {
    /// Opens a Zenoh session with `config` and starts serving. The embedded default
    /// configuration is [`default_zenoh_config`].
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

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// The embedded default: a peer listening on `tcp/127.0.0.1:7447`, multicast scouting off
/// (no router needed, nothing leaves the loopback interface).
pub fn default_zenoh_config() -> zenoh::Config {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"peer\"").expect("valid key");
    c.insert_json5("listen/endpoints", "[\"tcp/127.0.0.1:7447\"]")
        .expect("valid key");
    c.insert_json5("scouting/multicast/enabled", "false")
        .expect("valid key");
    c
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

fn control_loop(shared: Arc<Shared>, rx: Receiver<(MsgType, Query)>) {
    // Polls, so that it ends on `stop` even while the queryable still holds its sender.
    while !shared.stop.load(Ordering::SeqCst) {
        let (op, query) = match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(job) => job,
            Err(mpsc::RecvTimeoutError::Timeout) => continue,
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        };
        let payload = query.payload().map(|p| p.to_bytes());
        match server_request(&shared, op, payload.as_deref().unwrap_or(&[])) {
            Ok(bytes) => send(&query, bytes),
            Err(e) => send_error(&query, &e),
        }
    }
}

fn invalid(e: env_core::Error) -> ProtoError {
    ProtoError::new(ErrorCode::InvalidArgument, e.to_string())
}

fn server_request(
    shared: &Arc<Shared>,
    op: MsgType,
    payload: &[u8],
) -> Result<Vec<u8>, ProtoError> {
    let (h, req) = protocol::decode_request(payload, shared.limits.max_request_bytes)?;
    check_type(h.msg_type, op)?;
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
            if open.num_envs == 0 {
                return Err(ProtoError::new(
                    ErrorCode::InvalidArgument,
                    "num_envs must be at least 1",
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
            let config = EnvConfig::from_json(&open.config.to_string()).map_err(invalid)?;
            let n = open.num_envs as usize;
            let mut env = baselines::make_env(config, n, open.seed).map_err(invalid)?;
            if open.stream_offset != 0 {
                // As if these were envs `stream_offset..` of one larger vector.
                for i in 0..n {
                    env.reseed(i, open.seed, open.stream_offset.wrapping_add(i as u64))
                        .map_err(invalid)?;
                }
                env.reset(None, None).map_err(invalid)?;
            }
            let sid = {
                let sessions = lock(&shared.sessions);
                loop {
                    let s = format!("{:016x}", rand::random::<u64>());
                    if !sessions.contains_key(&s) {
                        break s;
                    }
                }
            };
            let spec = spec_json(&shared.id, &sid, &env, open.seed);
            let reply = serde_json::json!({"session": sid, "spec": spec});
            let last_active = Arc::new(AtomicU64::new(shared.now_ms()));
            let worker = SessionWorker {
                shared: shared.clone(),
                id: sid.clone(),
                spec: spec.to_string().into_bytes(),
                env,
                next_id: 1,
                last: None,
                reset_done: false,
                closed: false,
            };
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

fn check_type(got: MsgType, op: MsgType) -> Result<(), ProtoError> {
    if got != op {
        return Err(ProtoError::new(
            ErrorCode::Malformed,
            format!("message type {got:?} sent on the key of `{}`", op.op()),
        ));
    }
    Ok(())
}

/// The spec of a session (PROTOCOL.md § Spec).
pub fn spec_json(server: &str, session: &str, env: &VecEnv, seed: u64) -> serde_json::Value {
    let sig = env.signals();
    serde_json::json!({
        "protocol_version": protocol::VERSION,
        "server": server,
        "session": session,
        "num_envs": env.num_envs(),
        "obs_dim": env.obs_dim(),
        "seed": seed,
        "observation": {
            "dtype": "float32",
            "shape": [env.obs_dim()],
            "low": sig.iter().map(|s| s.low).collect::<Vec<_>>(),
            "high": sig.iter().map(|s| s.high).collect::<Vec<_>>(),
            "signals": sig,
        },
        "action": {
            "dtype": "float32",
            "shape": [1],
            "low": ACTION_LOW,
            "high": ACTION_HIGH,
        },
        "autoreset": env.config().autoreset,
        "config": env.config(),
    })
}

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

/// A reset as `env-py`'s `reset_each` does it: the selected envs with a seed restart their
/// generators from `(seed, stream_offset + i)`, then they reset. Checked first: on error
/// nothing changes.
fn reset<'a>(
    env: &'a mut VecEnv,
    seeds: &protocol::ResetSeeds,
    mask: Option<&[bool]>,
) -> env_core::Result<&'a [f32]> {
    let n = env.num_envs();
    if mask.is_some_and(|m| m.len() != n) {
        return env.reset(None, mask); // the core reports the mismatch, changing nothing
    }
    let per_env: Vec<Option<u64>> = match (&seeds.seeds, seeds.seed) {
        (Some(each), _) => {
            if each.len() != n {
                return Err(env_core::Error::input(
                    "seeds",
                    format!("has {} entries, the vector has {n} envs", each.len()),
                ));
            }
            each.clone()
        }
        (None, seed) => vec![seed; n],
    };
    for (i, seed) in per_env.into_iter().enumerate() {
        if let (true, Some(s)) = (mask.is_none_or(|m| m[i]), seed) {
            env.reseed(i, s, seeds.stream_offset.wrapping_add(i as u64))?;
        }
    }
    env.reset(None, mask)
}

/// One session: its env and request sequencing, owned by one thread.
struct SessionWorker {
    shared: Arc<Shared>,
    id: String,
    spec: Vec<u8>,
    env: VecEnv,
    /// Id the next new request must carry.
    next_id: u64,
    /// The last executed request (id, type) and its reply, resent on a retransmission.
    last: Option<(u64, MsgType, Vec<u8>)>,
    reset_done: bool,
    /// Closed (by request, timeout or shutdown): every request is refused.
    closed: bool,
}

impl SessionWorker {
    /// Answers one request; whether it closed the session.
    fn serve(&mut self, op: MsgType, query: &Query) -> bool {
        if self.closed {
            send_error(
                query,
                &ProtoError::new(
                    ErrorCode::UnknownSession,
                    format!("session `{}` was closed", self.id),
                ),
            );
            return false;
        }
        let payload = query.payload().map(|p| p.to_bytes());
        match self.request(op, payload.as_deref().unwrap_or(&[])) {
            Ok((bytes, close)) => {
                send(query, bytes);
                if close {
                    self.closed = true;
                    info!(session = %self.id, "session closed");
                }
                close
            }
            Err(e) => {
                send_error(query, &e);
                false
            }
        }
    }

    /// The worker thread of a queued session.
    fn run(mut self, rx: Receiver<Job>) {
        while let Ok(job) = rx.recv() {
            match job {
                Job::Stop(why) => {
                    debug!(session = %self.id, "stopping: {why}");
                    break;
                }
                Job::Request(op, query) => {
                    if self.serve(op, &query) {
                        lock(&self.shared.sessions).remove(&self.id);
                        break;
                    }
                }
            }
        }
        self.closed = true;
        // Requests still queued: the session is gone.
        while let Ok(job) = rx.try_recv() {
            if let Job::Request(op, q) = job {
                self.serve(op, &q);
            }
        }
    }

    /// Checks and executes one request; `Ok((reply, close))`. Errors change nothing.
    fn request(&mut self, op: MsgType, payload: &[u8]) -> Result<(Vec<u8>, bool), ProtoError> {
        let (h, req) = protocol::decode_request(payload, self.shared.limits.max_request_bytes)?;
        check_type(h.msg_type, op)?;
        if let Some((id, t, bytes)) = &self.last {
            if h.request_id == *id {
                if *t == op {
                    debug!(session = %self.id, id, "retransmission: resending the reply");
                    return Ok((bytes.clone(), false));
                }
                return Err(ProtoError::new(
                    ErrorCode::OutOfOrder,
                    format!(
                        "request id {id} was a {} request; the next id is {}",
                        t.op(),
                        self.next_id
                    ),
                ));
            }
        }
        if h.request_id != self.next_id {
            return Err(ProtoError::new(
                ErrorCode::OutOfOrder,
                format!(
                    "request id {} but session `{}` expects {}",
                    h.request_id, self.id, self.next_id
                ),
            ));
        }
        let rid = h.request_id;
        let n = self.env.num_envs();
        let d = self.env.obs_dim();
        let (reply, close) = match req {
            Request::Reset { seeds, mask } => {
                let obs = reset(&mut self.env, &seeds, mask.as_deref()).map_err(invalid)?;
                self.reset_done = true;
                (
                    protocol::encode_obs_reply(MsgType::ResetOk, rid, n, d, obs),
                    false,
                )
            }
            Request::Step { actions } => {
                if !self.reset_done {
                    return Err(ProtoError::new(
                        ErrorCode::OutOfOrder,
                        "reset the session before its first step",
                    ));
                }
                let t = Instant::now();
                self.env.step(&actions).map_err(invalid)?;
                let nanos = t.elapsed().as_nanos() as u64;
                self.shared.steps.fetch_add(1, Ordering::Relaxed);
                self.shared.step_nanos.fetch_add(nanos, Ordering::Relaxed);
                (self.step_reply(rid), false)
            }
            Request::Spec => (
                protocol::encode_json_reply(MsgType::SpecOk, rid, &self.spec),
                false,
            ),
            Request::Snapshot => (
                protocol::encode_json_reply(
                    MsgType::SnapshotOk,
                    rid,
                    self.env.snapshot().to_json().as_bytes(),
                ),
                false,
            ),
            Request::Restore { snapshot } => {
                let snap = EnvSnapshot::from_json(&snapshot).map_err(invalid)?;
                self.env.restore(&snap).map_err(invalid)?;
                self.reset_done = true;
                (
                    protocol::encode_obs_reply(
                        MsgType::RestoreOk,
                        rid,
                        n,
                        d,
                        self.env.observations(),
                    ),
                    false,
                )
            }
            Request::Close => (protocol::encode_empty(MsgType::CloseOk, rid), true),
            Request::Open(_) | Request::Info => {
                return Err(ProtoError::new(
                    ErrorCode::UnknownType,
                    "not a session request",
                ))
            }
        };
        self.next_id += 1;
        self.last = Some((rid, op, reply.clone()));
        Ok((reply, close))
    }

    fn step_reply(&self, rid: u64) -> Vec<u8> {
        let env = &self.env;
        let (n, d) = (env.num_envs(), env.obs_dim());
        let rewards: Vec<f64> = env.rewards().collect();
        let terminated: Vec<bool> = env.terminated().collect();
        let truncated: Vec<bool> = env.truncated().collect();
        let ended: Vec<usize> = (0..n).filter(|&i| terminated[i] || truncated[i]).collect();
        let final_obs = (!ended.is_empty()).then(|| {
            let mut f = vec![0.0f32; n * d];
            let src = env.final_observations();
            for &i in &ended {
                f[i * d..(i + 1) * d].copy_from_slice(&src[i * d..(i + 1) * d]);
            }
            f
        });
        let jerk: Vec<f64> = env.jerks().collect();
        let residual: Option<(Vec<f64>, Vec<f64>)> =
            (env.config().action_mode == ActionMode::Residual).then(|| {
                (
                    env.base_currents().collect(),
                    env.base_clamp_loads().collect(),
                )
            });
        let infos = if ended.is_empty() {
            Vec::new()
        } else {
            let episodes: Vec<serde_json::Value> = env
                .summaries()
                .enumerate()
                .filter_map(|(i, s)| s.map(|s| serde_json::json!({"env": i, "summary": s})))
                .collect();
            serde_json::json!({ "episodes": episodes })
                .to_string()
                .into_bytes()
        };
        protocol::encode_step_reply(
            rid,
            &StepReplyParts {
                n,
                d,
                rewards: &rewards,
                jerk: &jerk,
                residual: residual.as_ref().map(|(b, c)| (b.as_slice(), c.as_slice())),
                obs: env.observations(),
                final_obs: final_obs.as_deref(),
                terminated: &terminated,
                truncated: &truncated,
                infos: &infos,
            },
        )
    }
}
