//! The command line of `clutch-zenoh-server` (zenoh examples' layout: config file, then flags).

use crate::server::{default_zenoh_config, Limits, ServerOptions};
use clap::Parser;
use std::path::PathBuf;
use std::time::Duration;

/// Serves clutch-env environment sessions over Zenoh.
///
/// Clients open sessions (number of envs, environment options, seed) under
/// `<PREFIX>/<NAME>/open` and step them under `<PREFIX>/<NAME>/<SESSION>/step`; the protocol
/// is zenoh-bridge/PROTOCOL.md. Without `--config` and `--listen` the server is a Zenoh peer
/// listening on the Unix-domain socket `$XDG_RUNTIME_DIR/clutch-env/clutch.sock` (else
/// `/tmp/clutch-env-<uid>/clutch.sock`) in a directory only its user may enter, multicast
/// scouting off: no router needed, no other user can connect (SECURITY.md).
/// Logs go to stderr (filter with `--log` or `RUST_LOG`).
#[derive(Debug, Clone, Parser)]
#[command(name = "clutch-zenoh-server", version)]
pub struct Args {
    /// Zenoh endpoint to listen on, e.g. `tcp/127.0.0.1:7447` (repeatable). Replaces the
    /// config file's `listen.endpoints`. Default without `--config`: the private Unix-domain
    /// socket of the default deployment.
    #[arg(short, long = "listen", value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Zenoh endpoint to connect to: a router or other peers (repeatable). Replaces the
    /// config file's `connect.endpoints`.
    #[arg(short = 'e', long = "connect", value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Zenoh configuration file (JSON5): mode (peer, router, client), endpoints, TLS,
    /// user/password authentication, access control. Flags given beside it override it.
    #[arg(short, long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Key prefix: the server serves `<KEY>/<NAME>/**`.
    #[arg(long, value_name = "KEY", default_value = "clutch")]
    pub prefix: String,
    /// Server name in the keys (letters, digits, `-`, `_`, `.`). Default: the Zenoh session
    /// id, unique per run.
    #[arg(long, value_name = "NAME")]
    pub name: Option<String>,
    /// Most sessions open at once; `open` beyond it gets a `limit_exceeded` error.
    #[arg(long, value_name = "N", default_value_t = 64)]
    pub max_sessions: usize,
    /// Most envs per session.
    #[arg(long, value_name = "N", default_value_t = 4096)]
    pub max_envs: usize,
    /// Largest request accepted, in bytes; larger ones get an `oversized` error (Zenoh's
    /// transport drops messages over it plus 64 KiB before buffering them).
    #[arg(long, value_name = "BYTES", default_value_t = 64 << 20)]
    pub max_request_bytes: usize,
    /// Sessions without a request for this many seconds are closed; 0 = never.
    #[arg(long, value_name = "SECONDS", default_value_t = 600.0)]
    pub session_timeout: f64,
    /// Requests queued per session before `busy` errors.
    #[arg(long, value_name = "N", default_value_t = 64)]
    pub queue_depth: usize,
    /// Most sessions open at once per client (by the client id of its open requests;
    /// clients that give none share one count).
    #[arg(long, value_name = "N", default_value_t = 16)]
    pub max_sessions_per_client: usize,
    /// Seconds after an open within which the client must declare its liveliness token
    /// `…/<session>/client`; sessions never claimed are closed.
    #[arg(long, value_name = "SECONDS", default_value_t = 5.0)]
    pub claim_timeout: f64,
    /// Log filter (tracing `EnvFilter` syntax, e.g. `info`, `zenoh_bridge=debug`);
    /// `RUST_LOG` takes precedence when set.
    #[arg(long, value_name = "FILTER", default_value = "info")]
    pub log: String,
}

impl Args {
    /// The Zenoh configuration: the file (or the embedded default), then the flags.
    pub fn zenoh_config(&self) -> Result<zenoh::Config, String> {
        let mut c = match &self.config {
            Some(path) => zenoh::Config::from_file(path)
                .map_err(|e| format!("cannot load {}: {e}", path.display()))?,
            None => default_zenoh_config(),
        };
        for (key, eps) in [
            ("listen/endpoints", &self.listen),
            ("connect/endpoints", &self.connect),
        ] {
            if !eps.is_empty() {
                let json = serde_json::to_string(eps).expect("JSON");
                c.insert_json5(key, &json)
                    .map_err(|e| format!("bad endpoint in {eps:?}: {e}"))?;
            }
        }
        Ok(c)
    }

    /// The server options.
    pub fn options(&self) -> Result<ServerOptions, String> {
        if !(self.session_timeout.is_finite() && self.session_timeout >= 0.0) {
            return Err(format!(
                "--session-timeout {}: must be >= 0",
                self.session_timeout
            ));
        }
        if !(self.claim_timeout.is_finite() && self.claim_timeout > 0.0) {
            return Err(format!(
                "--claim-timeout {}: must be > 0",
                self.claim_timeout
            ));
        }
        Ok(ServerOptions {
            prefix: self.prefix.clone(),
            name: self.name.clone(),
            limits: Limits {
                max_sessions: self.max_sessions,
                max_envs: self.max_envs,
                max_request_bytes: self.max_request_bytes,
                session_timeout: (self.session_timeout > 0.0)
                    .then(|| Duration::from_secs_f64(self.session_timeout)),
                queue_depth: self.queue_depth,
                max_sessions_per_client: self.max_sessions_per_client,
                claim_timeout: Duration::from_secs_f64(self.claim_timeout),
            },
        })
    }
}
