//! One session: the worker that owns its `VecEnv`, sequences its requests (request ids,
//! retransmissions) and answers its operations.

use super::answer::{self, invalid, send_error, Auth};
use super::lock;
use super::shared::{Job, Last, Seq, Shared};
use crate::protocol::{
    self, ErrorCode, Header, MsgType, OpenRequest, ProtoError, Request, SessionKey,
};
use env_core::{EnvConfig, EnvSnapshot, VecEnv};
use std::hash::BuildHasher;
use std::sync::atomic::Ordering;
use std::sync::mpsc::Receiver;
use std::sync::{Arc, Mutex};
use std::time::Instant;
use tracing::{debug, info};
use zenoh::query::Query;

/// The env of an open request (its number of envs already checked against the server's
/// limits): env `i` draws from the stream `(seed, stream_offset + i)`. The env validates the
/// configuration, once.
pub(super) fn open_env(open: &OpenRequest) -> Result<VecEnv, ProtoError> {
    let config = EnvConfig::from_json(&open.config.to_string()).map_err(invalid)?;
    let n = usize::try_from(open.num_envs).unwrap_or(usize::MAX);
    baselines::make_env_at(config, n, open.seed, open.stream_offset).map_err(invalid)
}

/// The number of envs of a step request's `actions` with `action_dim` entries each.
fn h_n(actions: &[f32], action_dim: usize) -> usize {
    actions.len() / action_dim.max(1)
}

/// One session: its env and request sequencing, owned by its worker thread.
pub(super) struct SessionWorker {
    shared: Arc<Shared>,
    id: String,
    key: SessionKey,
    /// The spec reply's JSON.
    spec: Vec<u8>,
    env: VecEnv,
    /// The sequence shared with the queryable's callback; its `last` is resent on a
    /// byte-identical retransmission, new requests must carry a larger id.
    seq: Arc<Mutex<Seq>>,
    reset_done: bool,
    /// Closed (by request, timeout or shutdown): every request is refused.
    closed: bool,
}

impl SessionWorker {
    /// The worker of session `id` with its `key`, `spec` and `env`.
    pub(super) fn new(
        shared: Arc<Shared>,
        id: String,
        key: SessionKey,
        seq: Arc<Mutex<Seq>>,
        spec: &serde_json::Value,
        env: VecEnv,
    ) -> Self {
        Self {
            shared,
            id,
            key,
            spec: spec.to_string().into_bytes(),
            env,
            seq,
            reset_done: false,
            closed: false,
        }
    }

    /// Answers one request (transmission `counter`); whether it closed the session.
    fn serve(&mut self, op: MsgType, query: &Query, bytes: &[u8], counter: u64) -> bool {
        let key = self.key.clone();
        let auth: Auth<'_> = Some((&key, counter));
        if self.closed {
            send_error(
                query,
                bytes,
                &ProtoError::new(
                    ErrorCode::UnknownSession,
                    format!("session `{}` was closed", self.id),
                ),
                auth,
            );
            return false;
        }
        let answer = answer::decode(op, bytes, self.shared.limits.max_request_bytes)
            .and_then(|(h, req)| self.request(h, bytes, req));
        match answer {
            Ok((reply, close)) => {
                if close {
                    // Out of the table before the reply: a client that opens right after its
                    // close finds the slot free.
                    self.closed = true;
                    self.shared.remove_session(&self.id);
                    info!(session = %self.id, "session closed");
                }
                answer::send(query, &reply, auth);
                close
            }
            Err(e) => {
                send_error(query, bytes, &e, auth);
                false
            }
        }
    }

    /// The worker thread of a session: its requests in arrival order, off Zenoh's threads.
    pub(super) fn run(mut self, rx: Receiver<Job>) {
        while let Ok(job) = rx.recv() {
            match job {
                Job::Stop(why) => {
                    debug!(session = %self.id, "stopping: {why}");
                    break;
                }
                Job::Request(op, query, bytes, counter) => {
                    if self.serve(op, &query, &bytes, counter) {
                        break;
                    }
                }
            }
        }
        self.closed = true;
        // Requests still queued: the session is gone.
        while let Ok(job) = rx.try_recv() {
            if let Job::Request(op, q, bytes, counter) = job {
                self.serve(op, &q, &bytes, counter);
            }
        }
    }

    /// Sequences and executes one decoded request (`bytes` as received); `Ok((reply,
    /// close))`. Errors change nothing. The error names no id: it tells a sender nothing
    /// about the session's sequence.
    fn request(
        &mut self,
        h: Header,
        bytes: &[u8],
        req: Request,
    ) -> Result<(Vec<u8>, bool), ProtoError> {
        let hash = self.shared.hasher.hash_one(bytes);
        let last = lock(&self.seq).last.clone();
        if let Some(last) = &last {
            if h.request_id == last.id && hash == last.hash {
                debug!(session = %self.id, id = last.id, "retransmission: resending the reply");
                return Ok((last.reply.clone(), false));
            }
            if h.request_id <= last.id {
                return Err(ProtoError::new(
                    ErrorCode::OutOfOrder,
                    format!(
                        "request id {} is not newer than the session's last request, \
                         nor a byte-identical retransmission of it",
                        h.request_id
                    ),
                ));
            }
        }
        if h.request_id == 0 {
            return Err(ProtoError::new(
                ErrorCode::OutOfOrder,
                "session requests carry ids from 1",
            ));
        }
        let rid = h.request_id;
        let (reply, close) = self.execute(rid, req)?;
        lock(&self.seq).last = Some(Arc::new(Last {
            id: rid,
            hash,
            reply: reply.clone(),
        }));
        Ok((reply, close))
    }

    /// Executes a request in sequence; `Ok((reply, close))`. Errors change nothing.
    fn execute(&mut self, rid: u64, req: Request) -> Result<(Vec<u8>, bool), ProtoError> {
        let n = self.env.num_envs();
        let d = self.env.obs_dim();
        Ok(match req {
            Request::Reset { seeds, mask } => {
                let obs = self
                    .env
                    .reset_with(seeds.as_seeds(), mask.as_deref(), seeds.stream_offset)
                    .map_err(invalid)?;
                self.reset_done = true;
                (
                    protocol::encode_obs_reply(MsgType::ResetOk, rid, n, d, obs),
                    false,
                )
            }
            Request::Step {
                actions,
                action_dim,
            } => {
                // The env checks the total; the header's split into envs × entries must be
                // the session's too (2 × 2 entries are not 4 × 1).
                let dim = self.env.action_signals().len();
                if (h_n(&actions, action_dim), action_dim) != (n, dim) {
                    return Err(invalid(env_core::Error::input(
                        "actions",
                        format!(
                            "{} envs × {action_dim} entries per env, the session has {n} envs × \
                             {dim} (its action_mode's entries per env)",
                            h_n(&actions, action_dim),
                        ),
                    )));
                }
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
                (protocol::encode_step_reply(rid, &self.env.outputs()), false)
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
            // The server operations: not reached (routing queues only the others, by
            // `MsgType::is_server_op`), and left to that table rather than listed again.
            _ => {
                return Err(ProtoError::new(
                    ErrorCode::UnknownType,
                    "not a session request",
                ))
            }
        })
    }
}
