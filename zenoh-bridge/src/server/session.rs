//! One session: the worker that owns its `VecEnv`, sequences its requests (request ids,
//! retransmissions) and answers its operations.

use super::answer::{self, invalid, send_error};
use super::lock;
use super::routing::Shared;
use crate::protocol::{self, ErrorCode, Header, MsgType, OpenRequest, ProtoError, Request};
use env_core::{EnvConfig, EnvSnapshot, VecEnv};
use std::sync::atomic::Ordering;
use std::sync::mpsc::Receiver;
use std::sync::Arc;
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

/// What a queued session's worker thread receives.
pub(super) enum Job {
    /// A request on the key of an operation.
    Request(MsgType, Query),
    /// Stop (server shutdown, idle timeout).
    Stop(&'static str),
}

/// One session: its env and request sequencing, owned by one thread at a time.
pub(super) struct SessionWorker {
    shared: Arc<Shared>,
    id: String,
    /// The spec reply's JSON.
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
    /// The worker of session `id` with its `spec` and `env`.
    pub(super) fn new(
        shared: Arc<Shared>,
        id: String,
        spec: &serde_json::Value,
        env: VecEnv,
    ) -> Self {
        Self {
            shared,
            id,
            spec: spec.to_string().into_bytes(),
            env,
            next_id: 1,
            last: None,
            reset_done: false,
            closed: false,
        }
    }

    /// Refuses every later request.
    pub(super) fn close(&mut self) {
        self.closed = true;
    }

    /// Answers one request; whether it closed the session.
    pub(super) fn serve(&mut self, op: MsgType, query: &Query) -> bool {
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
        let answer = answer::decode(op, query, self.shared.limits.max_request_bytes)
            .and_then(|(h, req)| self.request(op, h, req));
        match answer {
            Ok((bytes, close)) => {
                answer::send(query, bytes);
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
    pub(super) fn run(mut self, rx: Receiver<Job>) {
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

    /// Sequences and executes one decoded request; `Ok((reply, close))`. Errors change
    /// nothing.
    fn request(
        &mut self,
        op: MsgType,
        h: Header,
        req: Request,
    ) -> Result<(Vec<u8>, bool), ProtoError> {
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
        let (reply, close) = self.execute(rid, req)?;
        self.next_id += 1;
        self.last = Some((rid, op, reply.clone()));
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
            Request::Open(_) | Request::Info => {
                return Err(ProtoError::new(
                    ErrorCode::UnknownType,
                    "not a session request",
                ))
            }
        })
    }
}
