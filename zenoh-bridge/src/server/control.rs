//! The server operations (`…/open`, `…/info`): the control thread that serves them one at a
//! time in arrival order, with the server's limits; an open's client check, its session's
//! worker and entry in the session table.

use super::answer;
use super::lock;
use super::session::{self, SessionWorker};
use super::shared::{Seq, SessionHandle, Shared};
use crate::protocol::{self, ErrorCode, MsgType, ProtoError, Request, SessionKey};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tracing::info;
use zenoh::query::Query;

/// The control thread: the server requests, in arrival order.
pub(super) fn run(shared: Arc<Shared>, rx: Receiver<(MsgType, Query)>) {
    // Polls, so that it ends on `stop` even while the queryable still holds its sender.
    while !shared.stop.load(Ordering::SeqCst) {
        let (op, query) = match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(job) => job,
            Err(mpsc::RecvTimeoutError::Timeout) => continue,
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        };
        let bytes = answer::payload(&query);
        let attachment = query.attachment().map(|a| a.to_bytes().into_owned());
        let key = query.key_expr().as_str().to_owned();
        let answer = server_request(&shared, op, &bytes, &key, attachment.as_deref());
        answer::reply(&query, &bytes, answer);
    }
}

/// The client key an open request counts against (`None`: anonymous), after checking its
/// signature and that its counter is newer than the client's last open's.
fn open_client(
    shared: &Shared,
    open: &protocol::OpenRequest,
    key: &str,
    bytes: &[u8],
    attachment: Option<&[u8]>,
) -> Result<Option<String>, ProtoError> {
    let Some(id) = &open.client else {
        return Ok(None);
    };
    let counter = attachment
        .and_then(|a| protocol::verify_open(id, key, bytes, a))
        .ok_or_else(|| {
            ProtoError::new(
                ErrorCode::InvalidArgument,
                "client: an open request naming a client must carry that client's signature \
                 (PROTOCOL.md § Authentication); leave `client` out to open anonymously",
            )
        })?;
    let mut clients = lock(&shared.clients);
    if clients.get(id).is_some_and(|&last| counter <= last) {
        return Err(ProtoError::new(
            ErrorCode::Replayed,
            "open counter not newer than this client's last: a replayed open is not served",
        ));
    }
    if clients.len() >= MAX_CLIENTS && !clients.contains_key(id) {
        // Forget the clients that hold no session.
        let holding: std::collections::HashSet<String> = lock(&shared.sessions)
            .values()
            .filter_map(|h| h.client.clone())
            .collect();
        clients.retain(|c, _| holding.contains(c));
    }
    clients.insert(id.clone(), counter);
    Ok(Some(id.clone()))
}

/// Client keys whose last open counter is kept beyond those holding sessions.
const MAX_CLIENTS: usize = 4096;

/// The answer to a server request (`bytes`, received on `query_key` with `attachment`) of
/// type `op`: its reply, or the error that refuses it.
fn server_request(
    shared: &Arc<Shared>,
    op: MsgType,
    bytes: &[u8],
    query_key: &str,
    attachment: Option<&[u8]>,
) -> Result<Vec<u8>, ProtoError> {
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
            let client = open_client(shared, &open, query_key, bytes, attachment)?;
            let (open_now, of_client) = {
                let sessions = lock(&shared.sessions);
                let mine = sessions.values().filter(|h| h.client == client).count();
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
            let seq = Arc::new(Mutex::new(Seq::default()));
            let worker = SessionWorker::new(
                shared.clone(),
                sid.clone(),
                key.clone(),
                seq.clone(),
                &spec,
                env,
            );
            let (tx, rx) = mpsc::sync_channel(l.queue_depth);
            std::thread::Builder::new()
                .name(format!("clutch-session-{sid}"))
                .spawn(move || worker.run(rx))
                .map_err(|e| ProtoError::new(ErrorCode::Internal, e.to_string()))?;
            let handle = SessionHandle {
                tx,
                key,
                last_active,
                client,
                seq,
                claimed: Arc::new(AtomicBool::new(false)),
                opened_ms: shared.now_ms(),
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
