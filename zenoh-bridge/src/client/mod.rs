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
//!
//! Modules: this one (errors, configuration, the [`Client`]: discovery, trust, open, the
//! pending reply of a query), `session` ([`RemoteEnv`]: one session's requests, counters,
//! retries and the acceptance of replies), `sharded` ([`ShardedEnv`]).

mod session;
mod sharded;

pub use session::{InFlight, RemoteEnv};
pub use sharded::{shard_sizes, ShardedEnv};

use crate::protocol::{self, ClientKey, MsgType, OpenRequest, ProtoError, SessionKey};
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
