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
//! token disappears (confirmed by a liveliness query: a token withdrawn by someone else does
//! not count) is reported as lost ([`ClientError::ServerLost`]) on the next request (or the
//! pending one). Every request carries a fresh request id, except a byte-identical retry of a
//! request that timed out: sending the same operation with the same content again reuses its
//! id, and the server answers with the original reply if it had executed it; anything else
//! is a new request with a new id. Every transmission (retries included) carries a new
//! transmission counter in its attachment.
//!
//! Trust (PROTOCOL.md § Authentication): a reply to a session request is the answer to the
//! transmission in flight only if its tag verifies against the session token and that
//! transmission's counter and it echoes the request id (an untagged error reply counts only
//! from the Zenoh id that answered the open); anything else is discarded, never raised. A
//! Zenoh error reply counts only from that Zenoh id or from Zenoh itself (the local timeout,
//! which has no replier). A `replayed` error to the transmission in flight (a sniffed copy of
//! it reached the server first) sends the same request again with a new counter. The open
//! and info replies are accepted only from a trusted replier: a node this client's Zenoh
//! session is directly linked to (the server peer of the default deployment), or, when the
//! client is linked to routers only, any replier (see SECURITY.md). Open requests are signed
//! with this process's [`ClientKey`], the key of the server's per-client quota. An endpoint
//! `unixsock-stream/<path>` is refused ([`ClientError::Untrusted`]) unless its directory is
//! private to this user ([`crate::local`]).

use crate::protocol::{self, ClientKey, MsgType, OpenRequest, ProtoError, SessionKey, StepReply};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};
use zenoh::query::{ConsolidationMode, Reply};
use zenoh::sample::SampleKind;
use zenoh::session::ZenohId;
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
    /// An error of one shard of a [`ShardedEnv`], with the shard's server.
    #[error("server `{server}`: {source}")]
    InShard {
        /// The shard's server.
        server: String,
        /// The shard's error.
        source: Box<ClientError>,
    },
    /// A request larger than the server's `--max-request-bytes` (from the open reply): not
    /// sent, since Zenoh drops a message over its transport limit without any reply. Its
    /// [`ClientError::code`] is `oversized`, as the server's reply to one slightly over.
    #[error("request on `{key}` of {bytes} bytes exceeds the server's limit of {limit} bytes (--max-request-bytes): not sent")]
    Oversized {
        /// The key of the request.
        key: String,
        /// Its size.
        bytes: usize,
        /// The server's limit.
        limit: usize,
    },
    /// A `unixsock-stream/` endpoint whose directory another user could enter or own: not
    /// connected to (whoever listens there may not be the server).
    #[error(transparent)]
    Untrusted(#[from] crate::local::Untrusted),
    /// The reply could not be understood, or the client was misused.
    #[error("protocol: {0}")]
    Protocol(String),
}

impl ClientError {
    /// The error code, for a server error.
    pub fn code(&self) -> Option<protocol::ErrorCode> {
        match self {
            ClientError::Remote(e) => Some(e.code),
            ClientError::Oversized { .. } => Some(protocol::ErrorCode::Oversized),
            ClientError::InShard { source, .. } => source.code(),
            _ => None,
        }
    }
}

/// Result alias of the client.
pub type Result<T> = std::result::Result<T, ClientError>;

fn zerr(e: impl std::fmt::Display) -> ClientError {
    ClientError::Zenoh(e.to_string())
}

/// This process's client key (one per process, whatever its clients and sessions), and the
/// counter of its open requests.
fn process_key() -> Result<&'static ClientKey> {
    static KEY: OnceLock<Option<ClientKey>> = OnceLock::new();
    KEY.get_or_init(ClientKey::generate)
        .as_ref()
        .ok_or_else(|| ClientError::Protocol("no random numbers for a client key".into()))
}

/// The counter of this process's open requests (strictly increasing, for the server's replay
/// check of its client key).
static OPEN_COUNTER: AtomicU64 = AtomicU64::new(1);

/// Retransmissions of one request after `replayed` errors (a sniffed copy of each reached the
/// server first) before the error is returned.
const REPLAYED_RETRIES: usize = 3;

/// A Zenoh configuration for a client connecting to `endpoints` (client mode, multicast
/// scouting off).
pub fn client_config(endpoints: &[&str]) -> zenoh::Config {
    client_config_from(None, &serde_json::Map::new(), endpoints).expect("valid keys")
}

/// A Zenoh configuration connecting to `endpoints` only (multicast scouting off), on top of
/// the JSON5 file `file` (if given) and the config keys of `keys` (`"transport/auth/..."`
/// paths or nested objects, e.g. TLS or user/password settings); client mode unless `keys`
/// sets `mode`.
pub fn client_config_from(
    file: Option<&std::path::Path>,
    keys: &serde_json::Map<String, serde_json::Value>,
    endpoints: &[&str],
) -> Result<zenoh::Config> {
    let mut c = match file {
        Some(path) => zenoh::Config::from_file(path)
            .map_err(|e| ClientError::Zenoh(format!("cannot load {}: {e}", path.display())))?,
        None => zenoh::Config::default(),
    };
    let mode = keys.get("mode").cloned().unwrap_or("client".into());
    let mut set = |key: &str, value: &serde_json::Value| {
        c.insert_json5(key, &value.to_string())
            .map_err(|e| ClientError::Zenoh(format!("config key `{key}` = {value}: {e}")))
    };
    set("mode", &mode)?;
    set("scouting/multicast/enabled", &false.into())?;
    for (key, value) in keys.iter().filter(|(k, _)| *k != "mode") {
        set(key, value)?;
    }
    set("connect/endpoints", &serde_json::json!(endpoints))?;
    Ok(c)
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
    /// A `unixsock-stream/` endpoint of `config` must lie in a directory private to this
    /// user ([`ClientError::Untrusted`] else, before connecting).
    pub fn new(config: zenoh::Config, prefix: &str, timeout: Duration) -> Result<Self> {
        crate::server::check_prefix(prefix).map_err(ClientError::Protocol)?;
        for ep in crate::local::config_endpoints(&config, "connect/endpoints") {
            crate::local::check_private(&ep)?;
        }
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

    /// A client of the default local deployment's server
    /// ([`crate::local::default_endpoint`]).
    pub fn connect_default() -> Result<Self> {
        Self::connect(&[&crate::local::default_endpoint()])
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
        // Keep the names a trusted replier answers for: a liveliness token planted by
        // someone else names no server.
        let probes: Vec<(String, Result<Pending>)> = names
            .into_iter()
            .map(|name| {
                let key = format!("{}/{name}/info", self.prefix);
                let p = self.send(&key, protocol::encode_empty(MsgType::Info, 0), None);
                (name, p)
            })
            .collect();
        Ok(probes
            .into_iter()
            .filter_map(|(name, p)| {
                let (bytes, _) = p.ok()?.wait_for(|r| self.trusted(r)).ok()?;
                protocol::decode_reply(&bytes, MsgType::InfoOk, 0).ok()?;
                Some(name)
            })
            .collect())
    }

    /// Zenoh ids of the nodes this client's session is linked to directly, and its own.
    fn direct(&self) -> (Vec<ZenohId>, bool) {
        let info = self.session.info();
        let peers: Vec<ZenohId> = info.peers_zid().wait().collect();
        let behind_router = peers.is_empty();
        let mut ids = peers;
        ids.extend(info.routers_zid().wait());
        ids.push(self.session.zid());
        (ids, behind_router)
    }

    /// Whether `reply` comes from a replier this client trusts for server requests: a node
    /// its session is directly linked to, or any node when it is linked to routers only.
    fn trusted(&self, reply: &Reply) -> bool {
        let (ids, behind_router) = self.direct();
        match reply.replier_id() {
            Some(r) => ids.contains(&r.zid()) || behind_router,
            None => behind_router,
        }
    }

    /// [`Client::servers`], polling every 50 ms until some appear or `within` has passed
    /// (then the empty list).
    pub fn discover(&self, within: Duration) -> Result<Vec<String>> {
        let deadline = Instant::now() + within;
        loop {
            let names = self.servers()?;
            if !names.is_empty() || Instant::now() >= deadline {
                return Ok(names);
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// The first server to appear within `within` (polling every 50 ms).
    pub fn wait_for_server(&self, within: Duration) -> Result<String> {
        self.discover(within)?
            .into_iter()
            .next()
            .ok_or_else(|| ClientError::NoServer {
                key: format!("{}/*/alive", self.prefix),
            })
    }

    /// The key prefix.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// Closes the Zenoh session (every clone of this client with it).
    pub fn close(&self) {
        let _ = self.session.close().wait();
    }

    /// Sends `payload` on `key` without waiting: [`Pending::wait_for`] gets the reply, so that
    /// requests to several servers run in parallel.
    /// `attachment`: the request's tag (session requests).
    pub fn send(
        &self,
        key: &str,
        payload: Vec<u8>,
        attachment: Option<Vec<u8>>,
    ) -> Result<Pending> {
        let start = Instant::now();
        let mut get = self
            .session
            .get(key)
            .payload(payload)
            .consolidation(ConsolidationMode::None)
            .timeout(self.timeout);
        if let Some(a) = attachment {
            get = get.attachment(a);
        }
        let replies = get.wait().map_err(zerr)?;
        Ok(Pending {
            replies,
            start,
            key: key.into(),
            timeout: self.timeout,
        })
    }

    /// Sends `payload` on `key` (a server request); the payload of the first reply (or Zenoh
    /// error reply) from a trusted replier, and the replier's Zenoh id.
    pub fn request(&self, key: &str, payload: Vec<u8>) -> Result<(Vec<u8>, Option<ZenohId>)> {
        self.request_with(key, payload, None)
    }

    /// [`Client::request`] with an attachment (an open request's signature).
    pub fn request_with(
        &self,
        key: &str,
        payload: Vec<u8>,
        attachment: Option<Vec<u8>>,
    ) -> Result<(Vec<u8>, Option<ZenohId>)> {
        self.send(key, payload, attachment)?
            .wait_for(|r| self.trusted(r))
    }

    /// Server information (PROTOCOL.md § Info).
    pub fn info(&self, server: &str) -> Result<serde_json::Value> {
        let (bytes, _) = self.request(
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
                    // A removal of some token on this key; `RemoteEnv::server_lost` confirms
                    // that none remains.
                    if s.kind() == SampleKind::Delete {
                        lost.store(true, Ordering::SeqCst);
                    }
                })
                .wait()
                .map_err(zerr)?
        };
        let me = process_key()?;
        let open = OpenRequest {
            num_envs: num_envs as u64,
            seed,
            stream_offset,
            config,
            client: Some(me.id().to_string()),
        };
        let key = format!("{}/{server}/open", self.prefix);
        let payload = protocol::encode_open(0, &open);
        let counter = OPEN_COUNTER.fetch_add(1, Ordering::SeqCst);
        let signature = me.open_attachment(&key, counter, &payload);
        let (bytes, replier) = self.request_with(&key, payload, Some(signature))?;
        let f = protocol::decode_reply(&bytes, MsgType::OpenOk, 0).map_err(ClientError::Remote)?;
        let reply: serde_json::Value =
            serde_json::from_slice(f.json).map_err(|e| ClientError::Protocol(e.to_string()))?;
        let session = reply["session"]
            .as_str()
            .ok_or_else(|| ClientError::Protocol("open reply without session".into()))?
            .to_string();
        let key = reply["token"]
            .as_str()
            .and_then(SessionKey::from_hex)
            .ok_or_else(|| ClientError::Protocol("open reply without a valid token".into()))?;
        let spec = reply["spec"].clone();
        let max_request_bytes = reply["max_request_bytes"]
            .as_u64()
            .map(|m| usize::try_from(m).unwrap_or(usize::MAX));
        // The client's liveliness for this session: when this process dies, the server
        // closes the session.
        let presence = self
            .session
            .liveliness()
            .declare_token(format!("{}/{server}/{session}/client", self.prefix))
            .wait()
            .map_err(zerr)?;
        let obs_dim = spec["obs_dim"]
            .as_u64()
            .ok_or_else(|| ClientError::Protocol("spec without obs_dim".into()))?
            as usize;
        let action_dim = spec["action"]["shape"][0]
            .as_u64()
            .filter(|&m| m >= 1)
            .ok_or_else(|| ClientError::Protocol("spec without an action shape".into()))?
            as usize;
        Ok(RemoteEnv {
            client: self.clone(),
            server: server.into(),
            session,
            auth: key,
            server_zid: replier,
            spec,
            num_envs,
            obs_dim,
            action_dim,
            max_request_bytes,
            next_id: 1,
            counter: 0,
            discarded: AtomicU64::new(0),
            unanswered: None,
            stream_offset,
            lost,
            lost_confirmed: AtomicBool::new(false),
            _watch: watch,
            _presence: Some(presence),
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
    /// The payload of the first reply (or Zenoh error reply) within the timeout that
    /// `accept` accepts, and its replier's Zenoh id; other replies are ignored.
    pub fn wait_for(self, accept: impl Fn(&Reply) -> bool) -> Result<(Vec<u8>, Option<ZenohId>)> {
        let timeout_error = || ClientError::Timeout {
            key: self.key.clone(),
            timeout: self.timeout,
        };
        let deadline = self.start + self.timeout + Duration::from_millis(100);
        let mut ignored = false;
        loop {
            match self.replies.recv_deadline(deadline) {
                Ok(Some(reply)) => {
                    if !accept(&reply) {
                        ignored = true;
                        continue;
                    }
                    let replier = reply.replier_id().map(|r| r.zid());
                    return match reply.result() {
                        Ok(sample) => Ok((sample.payload().to_bytes().into_owned(), replier)),
                        Err(e) => {
                            let bytes = e.payload().to_bytes();
                            if bytes.starts_with(&protocol::MAGIC) {
                                // The server's error reply to a wildcard key.
                                Ok((bytes.into_owned(), replier))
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
                    };
                }
                Ok(None) => return Err(timeout_error()),
                // The query ended without an accepted reply: at its timeout, or at once when
                // nothing serves the key.
                Err(_)
                    if ignored
                        || self.start.elapsed() + Duration::from_millis(20) >= self.timeout =>
                {
                    return Err(timeout_error())
                }
                Err(_) => {
                    return Err(ClientError::NoServer {
                        key: self.key.clone(),
                    })
                }
            }
        }
    }
}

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
    client: Client,
    server: String,
    session: String,
    /// The session token's key: requests are tagged with it, replies checked.
    auth: SessionKey,
    /// The Zenoh id that answered the open.
    server_zid: Option<ZenohId>,
    spec: serde_json::Value,
    num_envs: usize,
    obs_dim: usize,
    /// Action entries per env (the spec's action shape: 2 in `coordinated` mode).
    action_dim: usize,
    /// The server's request limit (open reply; `None` from servers that do not say).
    max_request_bytes: Option<usize>,
    /// The id of the next new request.
    next_id: u64,
    /// The counter of the last transmission (every transmission takes the next one).
    counter: u64,
    /// Replies discarded: not answering the transmission in flight (see [`RemoteEnv::discarded`]).
    discarded: AtomicU64,
    /// The last request that got no reply (timed out): its type, id and bytes. Only a
    /// byte-identical request (but for the id) reuses its id.
    unanswered: Option<(MsgType, u64, Vec<u8>)>,
    stream_offset: u64,
    /// Some token of the server's key was removed.
    lost: Arc<AtomicBool>,
    /// ... and a liveliness query confirmed that none remains.
    lost_confirmed: AtomicBool,
    _watch: zenoh::pubsub::Subscriber<()>,
    _presence: Option<zenoh::liveliness::LivelinessToken>,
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
        self.counter += 1;
        let counter = self.counter;
        let attachment = self.auth.request_attachment(&key, counter, &bytes);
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
        self.counter += 1;
        let counter = self.counter;
        let attachment = self.auth.request_attachment(key, counter, &bytes);
        let pending = self.client.send(key, bytes, Some(attachment))?;
        Ok(pending.wait_for(|r| self.accepts(key, counter, id, r))?.0)
    }

    /// The attachment of a new transmission of `bytes` on `key` (for tests that send it
    /// themselves, e.g. twice: a replay).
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
fn check_actions(actions: &[f32], num_envs: usize, action_dim: usize) -> Result<()> {
    if actions.len() == num_envs * action_dim {
        return Ok(());
    }
    Err(ClientError::Protocol(format!(
        "actions: {} entries, the session has {num_envs} envs × {action_dim} action entries",
        actions.len()
    )))
}

/// `f` of `shard`, its error named by the shard's server ([`ClientError::InShard`]).
fn in_shard<T>(shard: &mut RemoteEnv, f: impl FnOnce(&mut RemoteEnv) -> Result<T>) -> Result<T> {
    let server = shard.server.clone();
    f(shard).map_err(|e| shard_error(&server, e))
}

fn shard_error(server: &str, e: ClientError) -> ClientError {
    ClientError::InShard {
        server: server.to_string(),
        source: Box::new(e),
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
                let shard = client
                    .open_with_offset(server, size, seed, offset as u64, config.clone())
                    .map_err(|e| shard_error(server, e))?;
                shards.push(shard);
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
        self.reset_each(&vec![seed; self.num_envs()], mask, 0)
    }

    /// Resets the envs of `mask` (all without), env `i` reseeded from the stream
    /// `(seeds[i], stream_offset + i)` where `seeds[i]` is given (as one env of `num_envs`
    /// envs would); all observations. Every shard's request is sent before any reply is
    /// awaited.
    pub fn reset_each(
        &mut self,
        seeds: &[Option<u64>],
        mask: Option<&[bool]>,
        stream_offset: u64,
    ) -> Result<Vec<f32>> {
        let n = self.num_envs();
        for (what, len) in [
            ("seeds", Some(seeds.len())),
            ("mask", mask.map(<[bool]>::len)),
        ] {
            if len.is_some_and(|l| l != n) {
                return Err(ClientError::Protocol(format!(
                    "{what}: {} entries for {n} envs",
                    len.unwrap_or(0)
                )));
            }
        }
        let masks = mask.map(|m| self.split(m));
        let seeds = self.split(seeds);
        let mut offset = stream_offset;
        let mut pending = Vec::new();
        for (k, shard) in self.shards.iter_mut().enumerate() {
            // One seed for all when they agree (the shorter request), else one per env.
            let each = seeds[k];
            let all_same = each.iter().all(|s| *s == each[0]);
            let seeding = protocol::ResetSeeds {
                seed: if all_same { each[0] } else { None },
                seeds: (!all_same).then(|| each.to_vec()),
                stream_offset: offset,
            };
            offset += shard.num_envs() as u64;
            let m = masks.as_ref().map(|m| m[k]);
            pending.push(in_shard(shard, |s| s.begin_reset(&seeding, m))?);
        }
        let mut obs = Vec::new();
        for (shard, p) in self.shards.iter_mut().zip(pending) {
            obs.extend(in_shard(shard, |s| s.finish_obs(p))?);
        }
        Ok(obs)
    }

    /// The state of every shard (JSON texts, in shard order).
    pub fn snapshot(&mut self) -> Result<Vec<String>> {
        self.shards
            .iter_mut()
            .map(|s| in_shard(s, RemoteEnv::snapshot))
            .collect()
    }

    /// Puts every shard back to its snapshot (one text per shard, as
    /// [`ShardedEnv::snapshot`] returned them); the observations there.
    pub fn restore(&mut self, snapshots: &[String]) -> Result<Vec<f32>> {
        if snapshots.len() != self.shards.len() {
            return Err(ClientError::Protocol(format!(
                "snapshot: {} texts for {} shards",
                snapshots.len(),
                self.shards.len()
            )));
        }
        let mut obs = Vec::new();
        for (s, text) in self.shards.iter_mut().zip(snapshots) {
            obs.extend(in_shard(s, |s| s.restore(text))?);
        }
        Ok(obs)
    }

    /// Action entries per env (the shards agree: they have the same options).
    pub fn action_dim(&self) -> usize {
        self.shards.first().map_or(1, RemoteEnv::action_dim)
    }

    /// Steps every shard in parallel (`num_envs × action_dim` entries, row-major); the
    /// replies concatenated in shard order (episode infos renumbered to the whole vector).
    pub fn step(&mut self, actions: &[f32]) -> Result<StepReply> {
        let dim = self.action_dim();
        check_actions(actions, self.num_envs(), dim)?;
        let mut at = 0;
        let parts: Vec<&[f32]> = self
            .shards
            .iter()
            .map(|s| {
                let part = &actions[at..at + s.num_envs() * dim];
                at += part.len();
                part
            })
            .collect();
        let pending: Vec<_> = self
            .shards
            .iter_mut()
            .zip(parts)
            .map(|(s, a)| in_shard(s, |s| s.begin_step(a)))
            .collect::<Result<_>>()?;
        let mut out = StepReply::default();
        let mut episodes = Vec::new();
        let mut offset = 0;
        let n_total = self.num_envs();
        for (shard, p) in self.shards.iter_mut().zip(pending) {
            let r = in_shard(shard, |s| s.finish_step(p))?;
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

    /// The shards, mutably (e.g. to send one of them a request of its own).
    pub fn shards_mut(&mut self) -> &mut [RemoteEnv] {
        &mut self.shards
    }

    /// Closes every shard (all are tried; the first error is returned).
    pub fn close(self) -> Result<()> {
        let mut first = Ok(());
        for s in self.shards {
            let server = s.server().to_string();
            if let Err(e) = s.close().map_err(|e| shard_error(&server, e)) {
                if first.is_ok() {
                    first = Err(e);
                }
            }
        }
        first
    }
}
