//! One session on a server ([`RemoteEnv`]): its requests' ids and transmission counters,
//! retries, and which replies answer the transmission in flight (PROTOCOL.md
//! § Authentication, § Ordering).

use super::{Client, ClientError, Pending, Result, REPLAYED_RETRIES};
use crate::protocol::{self, MsgType, SessionKey, StepReply};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use zenoh::query::Reply;
use zenoh::session::ZenohId;
use zenoh::Wait;

/// A session request sent, its reply not yet received ([`RemoteEnv::finish_step`]).
pub struct InFlight {
    op: MsgType,
    id: u64,
    /// The transmission counter of the copy in flight.
    counter: u64,
    key: String,
    bytes: Vec<u8>,
    pending: Pending,
}

impl std::fmt::Debug for InFlight {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("InFlight")
            .field("key", &self.key)
            .field("id", &self.id)
            .finish()
    }
}

/// One session on a server: a remote vector of `num_envs` environments.
pub struct RemoteEnv {
    pub(super) client: Client,
    pub(super) server: String,
    pub(super) session: String,
    /// The session token's key: requests are tagged with it, replies checked.
    pub(super) auth: SessionKey,
    /// The Zenoh id that answered the open.
    pub(super) server_zid: Option<ZenohId>,
    pub(super) spec: serde_json::Value,
    pub(super) num_envs: usize,
    pub(super) obs_dim: usize,
    /// Action entries per env (the spec's action shape: 2 in `coordinated` mode).
    pub(super) action_dim: usize,
    /// The server's request limit (open reply; `None` from servers that do not say).
    pub(super) max_request_bytes: Option<usize>,
    /// The id of the next new request.
    pub(super) next_id: u64,
    /// The counter of the last transmission (every transmission takes the next one).
    pub(super) counter: u64,
    /// Replies discarded: not answering the transmission in flight (see [`RemoteEnv::discarded`]).
    pub(super) discarded: AtomicU64,
    /// The last request that got no reply (timed out): its type, id and bytes. Only a
    /// byte-identical request (but for the id) reuses its id.
    pub(super) unanswered: Option<(MsgType, u64, Vec<u8>)>,
    pub(super) stream_offset: u64,
    /// Some token of the server's key was removed.
    pub(super) lost: Arc<AtomicBool>,
    /// ... and a liveliness query confirmed that none remains.
    pub(super) lost_confirmed: AtomicBool,
    pub(super) _watch: zenoh::pubsub::Subscriber<()>,
    pub(super) _presence: Option<zenoh::liveliness::LivelinessToken>,
    pub(super) closed: bool,
}

impl std::fmt::Debug for RemoteEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RemoteEnv")
            .field("server", &self.server)
            .field("session", &self.session)
            .field("num_envs", &self.num_envs)
            .finish()
    }
}

impl RemoteEnv {
    /// The session id.
    pub fn id(&self) -> &str {
        &self.session
    }

    /// The server.
    pub fn server(&self) -> &str {
        &self.server
    }

    /// Number of envs.
    pub fn num_envs(&self) -> usize {
        self.num_envs
    }

    /// Observation dimension.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Action entries per env (1, or 2 in `coordinated` mode).
    pub fn action_dim(&self) -> usize {
        self.action_dim
    }

    /// The spec sent when the session opened.
    pub fn spec(&self) -> &serde_json::Value {
        &self.spec
    }

    /// Whether the server's liveliness token has disappeared: some token on its key was
    /// removed and a liveliness query finds none left (a token planted and withdrawn by
    /// another node does not make a live server lost).
    pub fn server_lost(&self) -> bool {
        if self.lost_confirmed.load(Ordering::SeqCst) {
            return true;
        }
        if !self.lost.swap(false, Ordering::SeqCst) {
            return false;
        }
        let alive = self
            .client
            .session
            .liveliness()
            .get(format!("{}/{}/alive", self.client.prefix, self.server))
            .timeout(Duration::from_millis(500))
            .wait()
            .map(|r| r.iter().any(|reply| reply.result().is_ok()))
            .unwrap_or(false);
        if !alive {
            self.lost_confirmed.store(true, Ordering::SeqCst);
        }
        !alive
    }

    /// Replies this session discarded so far: replies that did not answer the transmission
    /// in flight (a forged, replayed or stale reply, a Zenoh error reply from another node).
    pub fn discarded(&self) -> u64 {
        self.discarded.load(Ordering::Relaxed)
    }

    /// The request id the next new request will carry.
    pub fn next_request_id(&self) -> u64 {
        self.next_id
    }

    /// The key of an operation of this session.
    pub fn key(&self, op: MsgType) -> String {
        format!(
            "{}/{}/{}/{}",
            self.client.prefix,
            self.server,
            self.session,
            op.op()
        )
    }

    fn lost_error(&self) -> ClientError {
        ClientError::ServerLost {
            server: self.server.clone(),
        }
    }

    /// The id and bytes of a request of type `op` that `encode` builds for an id: the id of
    /// the request that timed out if this one is byte-identical to it (a retry), else a
    /// fresh one.
    fn prepare(&mut self, op: MsgType, encode: impl Fn(u64) -> Vec<u8>) -> (u64, Vec<u8>) {
        if let Some((uop, uid, ubytes)) = &self.unanswered {
            if *uop == op {
                let bytes = encode(*uid);
                if bytes == *ubytes {
                    return (*uid, bytes);
                }
            }
        }
        let id = self.next_id;
        self.next_id += 1;
        (id, encode(id))
    }

    /// Sends a request of type `op`, tagged with the session token.
    fn begin(&mut self, op: MsgType, encode: impl Fn(u64) -> Vec<u8>) -> Result<InFlight> {
        if self.closed {
            return Err(ClientError::Protocol("the session is closed".into()));
        }
        if self.server_lost() {
            return Err(self.lost_error());
        }
        let key = self.key(op);
        let (id, bytes) = self.prepare(op, encode);
        // Not sent (its id stays unused: ids may have gaps).
        if let Some(limit) = self.max_request_bytes.filter(|&m| bytes.len() > m) {
            return Err(ClientError::Oversized {
                key,
                bytes: bytes.len(),
                limit,
            });
        }
        self.transmit(op, id, key, bytes)
    }

    /// Sends request `bytes` (type `op`, id `id`) on `key` as a new transmission: the next
    /// counter, tagged with the session token.
    fn transmit(&mut self, op: MsgType, id: u64, key: String, bytes: Vec<u8>) -> Result<InFlight> {
        let attachment = self.attachment_for(&key, &bytes);
        let counter = self.counter;
        let pending = self.client.send(&key, bytes.clone(), Some(attachment))?;
        Ok(InFlight {
            op,
            id,
            counter,
            key,
            bytes,
            pending,
        })
    }

    /// Whether `reply` answers transmission `counter` of request `id` on `key`: tagged with
    /// the session's token and that counter, or an untagged error reply from the Zenoh id that
    /// answered the open (e.g. `unknown_session` once the server dropped the session), and
    /// echoing `id`. A Zenoh error reply counts only from that Zenoh id, or from Zenoh itself
    /// (its local timeout has no replier). Everything else is discarded.
    fn accepts(&self, key: &str, counter: u64, id: u64, reply: &Reply) -> bool {
        let ok = self.answers(key, counter, id, reply);
        if !ok {
            self.discarded.fetch_add(1, Ordering::Relaxed);
        }
        ok
    }

    fn answers(&self, key: &str, counter: u64, id: u64, reply: &Reply) -> bool {
        let replier = reply.replier_id().map(|r| r.zid());
        let from_server = self.server_zid.is_some() && replier == self.server_zid;
        match reply.result() {
            Ok(sample) => {
                let payload = sample.payload().to_bytes();
                if payload.len() < protocol::HEADER_LEN || protocol::peek_request_id(&payload) != id
                {
                    return false;
                }
                let tagged = sample.attachment().is_some_and(|a| {
                    self.auth
                        .verify_reply(key, counter, &payload, &a.to_bytes())
                });
                tagged || (from_server && payload[6] == MsgType::Error as u8)
            }
            Err(_) => from_server || replier.is_none(),
        }
    }

    /// Waits for the reply of [`RemoteEnv::begin`]; its bytes, checked for type and id. A
    /// `replayed` error (a copy of the transmission reached the server first) sends the
    /// request again with a new counter, at most [`REPLAYED_RETRIES`] times.
    fn finish(&mut self, mut f: InFlight) -> Result<Vec<u8>> {
        let mut replayed = 0;
        loop {
            let bytes = self.wait(f)?;
            let (op, id, key, request) = bytes.1;
            match protocol::decode_reply(&bytes.0, op.reply(), id) {
                Err(e)
                    if e.code == protocol::ErrorCode::Replayed && replayed < REPLAYED_RETRIES =>
                {
                    replayed += 1;
                    f = self.transmit(op, id, key, request)?;
                }
                Err(e) => return Err(ClientError::Remote(e)),
                Ok(_) => return Ok(bytes.0),
            }
        }
    }

    /// The accepted reply of a transmission, and the request (type, id, key, bytes).
    #[allow(clippy::type_complexity)]
    fn wait(&mut self, f: InFlight) -> Result<(Vec<u8>, (MsgType, u64, String, Vec<u8>))> {
        let InFlight {
            op,
            id,
            counter,
            key,
            bytes,
            pending,
        } = f;
        let result = pending.wait_for(|r| self.accepts(&key, counter, id, r));
        let reply = match result {
            Ok((b, _)) => {
                self.unanswered = None;
                b
            }
            Err(e @ (ClientError::Timeout { .. } | ClientError::NoServer { .. })) => {
                self.unanswered = Some((op, id, bytes));
                // A dead server ends the query before its token's removal may have arrived.
                let deadline = Instant::now() + Duration::from_millis(500);
                while !self.server_lost() && Instant::now() < deadline {
                    std::thread::sleep(Duration::from_millis(10));
                }
                return Err(if self.server_lost() {
                    self.lost_error()
                } else {
                    e
                });
            }
            Err(e) => return Err(e),
        };
        Ok((reply, (op, id, key, bytes)))
    }

    /// Sends `bytes` as they are on `key` as a new transmission, tagged with the session's
    /// token, and returns the accepted reply's bytes unchecked (for tests of the server's
    /// checks: the session's request ids are not touched). An unreadable header is sent with
    /// id 0 expected back.
    pub fn send_raw(&mut self, key: &str, bytes: Vec<u8>) -> Result<Vec<u8>> {
        let id = protocol::peek_request_id(&bytes);
        let attachment = self.attachment_for(key, &bytes);
        let counter = self.counter;
        let pending = self.client.send(key, bytes, Some(attachment))?;
        Ok(pending.wait_for(|r| self.accepts(key, counter, id, r))?.0)
    }

    /// The attachment of a new transmission of `bytes` on `key`: the next counter and its
    /// tag (also for tests that send a request themselves, e.g. twice: a replay).
    pub fn attachment_for(&mut self, key: &str, bytes: &[u8]) -> Vec<u8> {
        self.counter += 1;
        self.auth.request_attachment(key, self.counter, bytes)
    }

    fn call(&mut self, op: MsgType, encode: impl Fn(u64) -> Vec<u8>) -> Result<Vec<u8>> {
        let pending = self.begin(op, encode)?;
        self.finish(pending)
    }

    fn frame(bytes: &[u8]) -> protocol::Frame<'_> {
        protocol::decode_frame(bytes, usize::MAX).expect("checked by call()")
    }

    /// Resets the envs of `mask` (all if `None`), reseeding with `seed` (env `i` restarts
    /// from the stream `(seed, stream_offset + i)`, the offset of the session's open); the
    /// observations of all envs, `num_envs × obs_dim`.
    pub fn reset(&mut self, seed: Option<u64>, mask: Option<&[bool]>) -> Result<Vec<f32>> {
        let seeds = protocol::ResetSeeds {
            seed,
            seeds: None,
            stream_offset: self.stream_offset,
        };
        self.reset_seeds(&seeds, mask)
    }

    /// Resets with explicit seeding (one seed per env, any stream offset).
    pub fn reset_seeds(
        &mut self,
        seeds: &protocol::ResetSeeds,
        mask: Option<&[bool]>,
    ) -> Result<Vec<f32>> {
        let pending = self.begin_reset(seeds, mask)?;
        self.finish_obs(pending)
    }

    /// Sends a reset without waiting for its reply ([`RemoteEnv::finish_obs`]).
    pub fn begin_reset(
        &mut self,
        seeds: &protocol::ResetSeeds,
        mask: Option<&[bool]>,
    ) -> Result<InFlight> {
        self.begin(MsgType::Reset, |id| {
            protocol::encode_reset_seeds(id, seeds, mask)
        })
    }

    /// The observations of the reply of [`RemoteEnv::begin_reset`].
    pub fn finish_obs(&mut self, pending: InFlight) -> Result<Vec<f32>> {
        let bytes = self.finish(pending)?;
        let (_, _, obs) =
            protocol::decode_obs(&Self::frame(&bytes)).map_err(ClientError::Remote)?;
        Ok(obs)
    }

    /// The stream offset of the session's envs (its open's).
    pub fn stream_offset(&self) -> u64 {
        self.stream_offset
    }

    /// Steps every env with its action: `num_envs × action_dim` entries, row-major (env by
    /// env).
    pub fn step(&mut self, actions: &[f32]) -> Result<StepReply> {
        let pending = self.begin_step(actions)?;
        self.finish_step(pending)
    }

    /// Sends a step without waiting for its reply ([`RemoteEnv::finish_step`]).
    pub fn begin_step(&mut self, actions: &[f32]) -> Result<InFlight> {
        check_actions(actions, self.num_envs, self.action_dim)?;
        let dim = self.action_dim;
        self.begin(MsgType::Step, |id| {
            protocol::encode_step_entries(id, dim, actions)
        })
    }

    /// The reply of [`RemoteEnv::begin_step`].
    pub fn finish_step(&mut self, pending: InFlight) -> Result<StepReply> {
        let bytes = self.finish(pending)?;
        StepReply::decode(&Self::frame(&bytes)).map_err(ClientError::Remote)
    }

    /// Fetches the spec again.
    pub fn fetch_spec(&mut self) -> Result<serde_json::Value> {
        let bytes = self.call(MsgType::Spec, |id| {
            protocol::encode_empty(MsgType::Spec, id)
        })?;
        serde_json::from_slice(Self::frame(&bytes).json)
            .map_err(|e| ClientError::Protocol(e.to_string()))
    }

    /// The complete state of the session (JSON text).
    pub fn snapshot(&mut self) -> Result<String> {
        let bytes = self.call(MsgType::Snapshot, |id| {
            protocol::encode_empty(MsgType::Snapshot, id)
        })?;
        String::from_utf8(Self::frame(&bytes).json.to_vec())
            .map_err(|e| ClientError::Protocol(e.to_string()))
    }

    /// Puts the session back to `snapshot`; the observations there.
    pub fn restore(&mut self, snapshot: &str) -> Result<Vec<f32>> {
        let bytes = self.call(MsgType::Restore, |id| {
            protocol::encode_restore(id, snapshot)
        })?;
        let (_, _, obs) =
            protocol::decode_obs(&Self::frame(&bytes)).map_err(ClientError::Remote)?;
        Ok(obs)
    }

    /// Closes the session.
    pub fn close(mut self) -> Result<()> {
        self.close_inner()
    }

    fn close_inner(&mut self) -> Result<()> {
        if self.closed {
            return Ok(());
        }
        let r = self.call(MsgType::Close, |id| {
            protocol::encode_empty(MsgType::Close, id)
        });
        self.closed = true;
        self._presence = None;
        match r {
            Ok(_) => Ok(()),
            Err(e) if e.code() == Some(protocol::ErrorCode::UnknownSession) => Ok(()),
            Err(e) => Err(e),
        }
    }
}

impl Drop for RemoteEnv {
    /// Closes the session (best effort, without waiting longer than one second).
    fn drop(&mut self) {
        if !self.closed && !self.lost_confirmed.load(Ordering::SeqCst) {
            self.client.timeout = self.client.timeout.min(Duration::from_secs(1));
            let _ = self.close_inner();
        }
    }
}

/// `actions` must hold `num_envs × action_dim` entries.
pub(super) fn check_actions(actions: &[f32], num_envs: usize, action_dim: usize) -> Result<()> {
    if actions.len() == num_envs * action_dim {
        return Ok(());
    }
    Err(ClientError::Protocol(format!(
        "actions: {} entries, the session has {num_envs} envs × {action_dim} action entries",
        actions.len()
    )))
}
