//! Rust client: open sessions on a server and step them.
//!
//! ```no_run
//! use zenoh_bridge::client::Client;
//! # fn main() -> Result<(), zenoh_bridge::client::ClientError> {
//! let client = Client::connect(&["tcp/127.0.0.1:7447"])?;
//! let server = client.wait_for_server(std::time::Duration::from_secs(5))?;
//! let mut env = client.open(&server, 8, 42, serde_json::json!({"time_limit": 1.0}))?;
//! let obs = env.reset(None, None)?;
//! let out = env.step(&vec![0.0; 8])?;
//! env.close()?;
//! # let _ = (obs, out); Ok(()) }
//! ```
//!
//! Each request waits for its reply up to the client's timeout; a server whose liveliness
//! token disappears is reported as lost ([`ClientError::ServerLost`]) on the next request (or
//! the pending one). A request that failed with an error reply consumed nothing: it may be
//! sent again. After a timeout, sending the same operation again carries the same request id,
//! and the server answers with the original reply if it had executed it.

use crate::protocol::{self, MsgType, OpenRequest, ProtoError, StepReply};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use zenoh::query::ConsolidationMode;
use zenoh::sample::SampleKind;
use zenoh::Wait;

/// Errors of the client.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// Zenoh failed (configuration, connection).
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// No reply within the timeout.
    #[error("no reply on `{key}` within {timeout:?}")]
    Timeout {
        /// The key of the request.
        key: String,
        /// The timeout.
        timeout: Duration,
    },
    /// The query ended without any reply: nothing serves the key.
    #[error("no server answered on `{key}` (is the server running, the endpoint right, access allowed?)")]
    NoServer {
        /// The key of the request.
        key: String,
    },
    /// The server's liveliness token disappeared.
    #[error("server `{server}` is lost (its liveliness token disappeared): its sessions are gone")]
    ServerLost {
        /// The server.
        server: String,
    },
    /// The server answered with an error.
    #[error("server error {0}")]
    Remote(ProtoError),
    /// The reply could not be understood, or the client was misused.
    #[error("protocol: {0}")]
    Protocol(String),
}

impl ClientError {
    /// The error code, for a server error.
    pub fn code(&self) -> Option<protocol::ErrorCode> {
        match self {
            ClientError::Remote(e) => Some(e.code),
            _ => None,
        }
    }
}

/// Result alias of the client.
pub type Result<T> = std::result::Result<T, ClientError>;

fn zerr(e: impl std::fmt::Display) -> ClientError {
    ClientError::Zenoh(e.to_string())
}

/// A Zenoh configuration for a client connecting to `endpoints` (client mode, multicast
/// scouting off).
pub fn client_config(endpoints: &[&str]) -> zenoh::Config {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"client\"").expect("valid key");
    c.insert_json5(
        "connect/endpoints",
        &serde_json::to_string(endpoints).expect("JSON"),
    )
    .expect("valid key");
    c.insert_json5("scouting/multicast/enabled", "false")
        .expect("valid key");
    c
}

/// A Zenoh session talking to servers under one key prefix.
#[derive(Clone)]
pub struct Client {
    session: zenoh::Session,
    prefix: String,
    timeout: Duration,
}

impl std::fmt::Debug for Client {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Client")
            .field("prefix", &self.prefix)
            .field("timeout", &self.timeout)
            .finish()
    }
}

impl Client {
    /// Opens a Zenoh session with `config`; keys under `prefix`, requests time out after
    /// `timeout`.
    pub fn new(config: zenoh::Config, prefix: &str, timeout: Duration) -> Result<Self> {
        crate::server::check_prefix(prefix).map_err(ClientError::Protocol)?;
        let session = zenoh::open(config).wait().map_err(zerr)?;
        Ok(Self {
            session,
            prefix: prefix.into(),
            timeout,
        })
    }

    /// A client of [`client_config`], prefix `clutch`, timeout 10 s.
    pub fn connect(endpoints: &[&str]) -> Result<Self> {
        Self::new(client_config(endpoints), "clutch", Duration::from_secs(10))
    }

    /// The same client with another request timeout.
    pub fn with_timeout(mut self, timeout: Duration) -> Self {
        self.timeout = timeout;
        self
    }

    /// The request timeout.
    pub fn timeout(&self) -> Duration {
        self.timeout
    }

    /// The Zenoh session.
    pub fn zenoh_session(&self) -> &zenoh::Session {
        &self.session
    }

    /// Names of the servers whose liveliness tokens are visible, sorted.
    pub fn servers(&self) -> Result<Vec<String>> {
        let replies = self
            .session
            .liveliness()
            .get(format!("{}/*/alive", self.prefix))
            .timeout(self.timeout.min(Duration::from_secs(2)))
            .wait()
            .map_err(zerr)?;
        let mut names = Vec::new();
        while let Ok(reply) = replies.recv() {
            if let Ok(sample) = reply.result() {
                let key = sample.key_expr().as_str();
                if let Some(name) = key
                    .strip_prefix(&format!("{}/", self.prefix))
                    .and_then(|r| r.strip_suffix("/alive"))
                {
                    names.push(name.to_string());
                }
            }
        }
        names.sort();
        names.dedup();
        Ok(names)
    }

    /// The first server to appear within `within` (polling every 50 ms).
    pub fn wait_for_server(&self, within: Duration) -> Result<String> {
        let deadline = Instant::now() + within;
        loop {
            if let Some(s) = self.servers()?.into_iter().next() {
                return Ok(s);
            }
            if Instant::now() >= deadline {
                return Err(ClientError::NoServer {
                    key: format!("{}/*/alive", self.prefix),
                });
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Sends `payload` on `key` without waiting: [`Pending::wait`] gets the reply, so that
    /// requests to several servers run in parallel.
    pub fn send(&self, key: &str, payload: Vec<u8>) -> Result<Pending> {
        let start = Instant::now();
        let replies = self
            .session
            .get(key)
            .payload(payload)
            .consolidation(ConsolidationMode::None)
            .timeout(self.timeout)
            .wait()
            .map_err(zerr)?;
        Ok(Pending {
            replies,
            start,
            key: key.into(),
            timeout: self.timeout,
        })
    }

    /// Sends `payload` on `key`; the payload of the first reply (or Zenoh error reply).
    pub fn request(&self, key: &str, payload: Vec<u8>) -> Result<Vec<u8>> {
        self.send(key, payload)?.wait()
    }

    /// Server information (PROTOCOL.md § Info).
    pub fn info(&self, server: &str) -> Result<serde_json::Value> {
        let bytes = self.request(
            &format!("{}/{server}/info", self.prefix),
            protocol::encode_empty(MsgType::Info, 0),
        )?;
        let f = protocol::decode_reply(&bytes, MsgType::InfoOk, 0).map_err(ClientError::Remote)?;
        serde_json::from_slice(f.json).map_err(|e| ClientError::Protocol(e.to_string()))
    }

    /// Opens a session of `num_envs` envs with environment options `config` (an object of
    /// `EnvConfig` fields) on `server`.
    pub fn open(
        &self,
        server: &str,
        num_envs: usize,
        seed: u64,
        config: serde_json::Value,
    ) -> Result<RemoteEnv> {
        self.open_with_offset(server, num_envs, seed, 0, config)
    }

    /// Like [`Client::open`], for envs `stream_offset..stream_offset + num_envs` of a larger
    /// vector (their random streams are those envs'): a shard.
    pub fn open_with_offset(
        &self,
        server: &str,
        num_envs: usize,
        seed: u64,
        stream_offset: u64,
        config: serde_json::Value,
    ) -> Result<RemoteEnv> {
        let lost = Arc::new(AtomicBool::new(false));
        let watch = {
            let lost = lost.clone();
            self.session
                .liveliness()
                .declare_subscriber(format!("{}/{server}/alive", self.prefix))
                .history(true)
                .callback(move |s| {
                    if s.kind() == SampleKind::Delete {
                        lost.store(true, Ordering::SeqCst);
                    }
                })
                .wait()
                .map_err(zerr)?
        };
        let open = OpenRequest {
            num_envs: num_envs as u64,
            seed,
            stream_offset,
            config,
        };
        let bytes = self.request(
            &format!("{}/{server}/open", self.prefix),
            protocol::encode_open(0, &open),
        )?;
        let f = protocol::decode_reply(&bytes, MsgType::OpenOk, 0).map_err(ClientError::Remote)?;
        let reply: serde_json::Value =
            serde_json::from_slice(f.json).map_err(|e| ClientError::Protocol(e.to_string()))?;
        let session = reply["session"]
            .as_str()
            .ok_or_else(|| ClientError::Protocol("open reply without session".into()))?
            .to_string();
        let spec = reply["spec"].clone();
        let obs_dim = spec["obs_dim"]
            .as_u64()
            .ok_or_else(|| ClientError::Protocol("spec without obs_dim".into()))?
            as usize;
        Ok(RemoteEnv {
            client: self.clone(),
            server: server.into(),
            session,
            spec,
            num_envs,
            obs_dim,
            next_id: 1,
            stream_offset,
            lost,
            _watch: watch,
            closed: false,
        })
    }
}

/// A request sent, its reply not yet received.
pub struct Pending {
    replies: zenoh::handlers::FifoChannelHandler<zenoh::query::Reply>,
    start: Instant,
    key: String,
    timeout: Duration,
}

impl Pending {
    /// The payload of the first reply (or Zenoh error reply), within the timeout.
    pub fn wait(self) -> Result<Vec<u8>> {
        let timeout_error = || ClientError::Timeout {
            key: self.key.clone(),
            timeout: self.timeout,
        };
        match self
            .replies
            .recv_deadline(self.start + self.timeout + Duration::from_millis(100))
        {
            Ok(Some(reply)) => match reply.result() {
                Ok(sample) => Ok(sample.payload().to_bytes().into_owned()),
                Err(e) => {
                    let bytes = e.payload().to_bytes();
                    if bytes.starts_with(&protocol::MAGIC) {
                        // The server's error reply to a wildcard key.
                        Ok(bytes.into_owned())
                    } else if &*bytes == b"Timeout" {
                        // Zenoh's own reply when the query times out.
                        Err(timeout_error())
                    } else {
                        Err(ClientError::Zenoh(format!(
                            "error reply on `{}`: {}",
                            self.key,
                            String::from_utf8_lossy(&bytes)
                        )))
                    }
                }
            },
            Ok(None) => Err(timeout_error()),
            // The query ended without reply: at its timeout, or at once when nothing serves
            // the key.
            Err(_) if self.start.elapsed() + Duration::from_millis(20) >= self.timeout => {
                Err(timeout_error())
            }
            Err(_) => Err(ClientError::NoServer {
                key: self.key.clone(),
            }),
        }
    }
}

/// One session on a server: a remote vector of `num_envs` environments.
pub struct RemoteEnv {
    client: Client,
    server: String,
    session: String,
    spec: serde_json::Value,
    num_envs: usize,
    obs_dim: usize,
    next_id: u64,
    stream_offset: u64,
    lost: Arc<AtomicBool>,
    _watch: zenoh::pubsub::Subscriber<()>,
    closed: bool,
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

    /// The spec sent when the session opened.
    pub fn spec(&self) -> &serde_json::Value {
        &self.spec
    }

    /// Whether the server's liveliness token has disappeared.
    pub fn server_lost(&self) -> bool {
        self.lost.load(Ordering::SeqCst)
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

    /// Sends a request of type `op` (built for id [`RemoteEnv::next_request_id`]).
    fn begin(&self, op: MsgType, payload: Vec<u8>) -> Result<(MsgType, Pending)> {
        if self.closed {
            return Err(ClientError::Protocol("the session is closed".into()));
        }
        if self.server_lost() {
            return Err(self.lost_error());
        }
        Ok((op, self.client.send(&self.key(op), payload)?))
    }

    /// Waits for the reply of [`RemoteEnv::begin`]; its bytes, checked for type and id.
    fn finish(&mut self, (op, pending): (MsgType, Pending)) -> Result<Vec<u8>> {
        let bytes = match pending.wait() {
            Ok(b) => b,
            Err(e @ (ClientError::Timeout { .. } | ClientError::NoServer { .. })) => {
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
        protocol::decode_reply(&bytes, op.reply(), self.next_id).map_err(ClientError::Remote)?;
        self.next_id += 1;
        Ok(bytes)
    }

    fn call(&mut self, op: MsgType, payload: Vec<u8>) -> Result<Vec<u8>> {
        let pending = self.begin(op, payload)?;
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
        let bytes = self.call(
            MsgType::Reset,
            protocol::encode_reset_seeds(self.next_id, seeds, mask),
        )?;
        let (_, _, obs) =
            protocol::decode_obs(&Self::frame(&bytes)).map_err(ClientError::Remote)?;
        Ok(obs)
    }

    /// Steps every env with its action.
    pub fn step(&mut self, actions: &[f32]) -> Result<StepReply> {
        let pending = self.begin_step(actions)?;
        self.finish_step(pending)
    }

    /// Sends a step without waiting for its reply ([`RemoteEnv::finish_step`]).
    pub fn begin_step(&self, actions: &[f32]) -> Result<(MsgType, Pending)> {
        self.begin(MsgType::Step, protocol::encode_step(self.next_id, actions))
    }

    /// The reply of [`RemoteEnv::begin_step`].
    pub fn finish_step(&mut self, pending: (MsgType, Pending)) -> Result<StepReply> {
        let bytes = self.finish(pending)?;
        StepReply::decode(&Self::frame(&bytes)).map_err(ClientError::Remote)
    }

    /// Fetches the spec again.
    pub fn fetch_spec(&mut self) -> Result<serde_json::Value> {
        let bytes = self.call(
            MsgType::Spec,
            protocol::encode_empty(MsgType::Spec, self.next_id),
        )?;
        serde_json::from_slice(Self::frame(&bytes).json)
            .map_err(|e| ClientError::Protocol(e.to_string()))
    }

    /// The complete state of the session (JSON text).
    pub fn snapshot(&mut self) -> Result<String> {
        let bytes = self.call(
            MsgType::Snapshot,
            protocol::encode_empty(MsgType::Snapshot, self.next_id),
        )?;
        String::from_utf8(Self::frame(&bytes).json.to_vec())
            .map_err(|e| ClientError::Protocol(e.to_string()))
    }

    /// Puts the session back to `snapshot`; the observations there.
    pub fn restore(&mut self, snapshot: &str) -> Result<Vec<f32>> {
        let bytes = self.call(
            MsgType::Restore,
            protocol::encode_restore(self.next_id, snapshot),
        )?;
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
        let r = self.call(
            MsgType::Close,
            protocol::encode_empty(MsgType::Close, self.next_id),
        );
        self.closed = true;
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
        if !self.closed && !self.server_lost() {
            self.client.timeout = self.client.timeout.min(Duration::from_secs(1));
            let _ = self.close_inner();
        }
    }
}

/// Sizes of `shards` shards of `num_envs` envs: as equal as possible, the first ones larger.
pub fn shard_sizes(num_envs: usize, shards: usize) -> Vec<usize> {
    (0..shards)
        .map(|k| num_envs / shards + usize::from(k < num_envs % shards))
        .collect()
}

/// One vector env sharded over sessions on several servers, stepped in parallel (every
/// shard's request is sent before any reply is awaited). Shard `k` holds envs
/// `a_k..a_k + m_k` of the vector with their random streams, so that the whole equals one
/// env of `num_envs` envs bit for bit.
#[derive(Debug)]
pub struct ShardedEnv {
    shards: Vec<RemoteEnv>,
}

impl ShardedEnv {
    /// Opens `num_envs` envs over `servers` (client and server name each), split by
    /// [`shard_sizes`]. Shards of size 0 are left out.
    pub fn open(
        servers: &[(&Client, &str)],
        num_envs: usize,
        seed: u64,
        config: serde_json::Value,
    ) -> Result<Self> {
        if servers.is_empty() {
            return Err(ClientError::Protocol("no server to shard over".into()));
        }
        let mut shards = Vec::new();
        let mut offset = 0;
        for (&(client, server), size) in servers.iter().zip(shard_sizes(num_envs, servers.len())) {
            if size > 0 {
                shards.push(client.open_with_offset(
                    server,
                    size,
                    seed,
                    offset as u64,
                    config.clone(),
                )?);
            }
            offset += size;
        }
        Ok(Self { shards })
    }

    /// The shards.
    pub fn shards(&self) -> &[RemoteEnv] {
        &self.shards
    }

    /// Total number of envs.
    pub fn num_envs(&self) -> usize {
        self.shards.iter().map(RemoteEnv::num_envs).sum()
    }

    fn split<'a, T>(&self, v: &'a [T]) -> Vec<&'a [T]> {
        let mut at = 0;
        self.shards
            .iter()
            .map(|s| {
                let part = &v[at..at + s.num_envs()];
                at += s.num_envs();
                part
            })
            .collect()
    }

    /// Resets (as one env of `num_envs` envs would); all observations.
    pub fn reset(&mut self, seed: Option<u64>, mask: Option<&[bool]>) -> Result<Vec<f32>> {
        if mask.is_some_and(|m| m.len() != self.num_envs()) {
            return Err(ClientError::Protocol(format!(
                "mask of {} entries for {} envs",
                mask.map_or(0, <[bool]>::len),
                self.num_envs()
            )));
        }
        let masks = mask.map(|m| self.split(m));
        let mut obs = Vec::new();
        for (k, shard) in self.shards.iter_mut().enumerate() {
            let m = masks.as_ref().map(|m| m[k]);
            obs.extend(shard.reset(seed, m)?);
        }
        Ok(obs)
    }

    /// Steps every shard in parallel; the replies concatenated in shard order (episode
    /// infos renumbered to the whole vector).
    pub fn step(&mut self, actions: &[f32]) -> Result<StepReply> {
        if actions.len() != self.num_envs() {
            return Err(ClientError::Protocol(format!(
                "{} actions for {} envs",
                actions.len(),
                self.num_envs()
            )));
        }
        let parts = self.split(actions);
        let pending: Vec<_> = self
            .shards
            .iter()
            .zip(parts)
            .map(|(s, a)| s.begin_step(a))
            .collect::<Result<_>>()?;
        let mut out = StepReply::default();
        let mut episodes = Vec::new();
        let mut offset = 0;
        let n_total = self.num_envs();
        for (shard, p) in self.shards.iter_mut().zip(pending) {
            let r = shard.finish_step(p)?;
            out.d = r.d;
            out.rewards.extend(&r.rewards);
            out.jerk.extend(&r.jerk);
            if let Some(c) = &r.clamp_load_ref {
                out.clamp_load_ref.get_or_insert_with(Vec::new).extend(c);
            }
            out.obs.extend(&r.obs);
            out.terminated.extend(&r.terminated);
            out.truncated.extend(&r.truncated);
            out.reset_in_step.extend(&r.reset_in_step);
            if let Some(b) = &r.base_current {
                out.base_current.get_or_insert_with(Vec::new).extend(b);
            }
            if r.final_obs.is_some() || out.final_obs.is_some() {
                let f = out.final_obs.get_or_insert_with(|| vec![0.0; offset * r.d]);
                f.resize(offset * r.d, 0.0);
                f.extend(r.final_obs.unwrap_or_else(|| vec![0.0; r.n * r.d]));
            }
            if let Some(eps) = r.infos["episodes"].as_array() {
                for e in eps {
                    let mut e = e.clone();
                    e["env"] = serde_json::json!(e["env"].as_u64().unwrap_or(0) + offset as u64);
                    episodes.push(e);
                }
            }
            offset += r.n;
        }
        out.n = n_total;
        if !episodes.is_empty() {
            out.infos = serde_json::json!({ "episodes": episodes });
        }
        Ok(out)
    }

    /// Closes every shard (all are tried; the first error is returned).
    pub fn close(self) -> Result<()> {
        let mut first = Ok(());
        for s in self.shards {
            if let Err(e) = s.close() {
                if first.is_ok() {
                    first = Err(e);
                }
            }
        }
        first
    }
}
