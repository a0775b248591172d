//! The remote client of `clutch_env.remote`: zenoh-bridge's Rust client
//! ([`zenoh_bridge::client`]) bound into the package, so that the Rust and the Python fronts
//! share one implementation of the protocol: framing, code tables, trust and replay rules,
//! retries, sharding (PROTOCOL.md). The Python layer (`clutch_env/remote/_shards.py`) checks
//! the arguments as the local fronts do and builds the infos; this module connects, opens the
//! shards, sends the requests (without the GIL) and turns the client's errors into the
//! exceptions of `clutch_env.remote._errors`.

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::time::Duration;
use zenoh_bridge::client::{client_config_from, Client, ClientError, ShardedEnv};
use zenoh_bridge::protocol::{ErrorCode, MsgType, VERSION};

/// The exception of `clutch_env.remote._errors` named `class`, with `message`.
fn remote_error(py: Python<'_>, class: &str, message: String) -> PyErr {
    let made = py
        .import("clutch_env.remote._errors")
        .and_then(|m| m.getattr(class))
        .and_then(|c| c.call1((message.clone(),)));
    match made {
        Ok(e) => PyErr::from_value(e),
        Err(e) => e,
    }
}

/// The Python exception of a client error; `endpoint` is the link it came through, `timeout`
/// the request timeout in seconds (for the messages).
fn to_py(py: Python<'_>, e: ClientError, endpoint: &str, timeout: f64) -> PyErr {
    let (server, e) = match e {
        ClientError::InShard { server, source } => (server, *source),
        e => ("?".to_string(), e),
    };
    match e {
        ClientError::Remote(p) => {
            let made = py
                .import("clutch_env.remote._errors")
                .and_then(|m| m.getattr("server_error"))
                .and_then(|f| f.call1((p.code as u16, p.message, server)));
            match made {
                Ok(e) => PyErr::from_value(e),
                Err(e) => e,
            }
        }
        ClientError::Oversized { key, bytes, limit } => remote_error(
            py,
            "OversizedRequestError",
            format!(
                "request on `{key}` of {bytes} bytes exceeds the limit of server '{server}' \
                 ({limit} bytes, --max-request-bytes): not sent"
            ),
        ),
        ClientError::Timeout { key, .. } => remote_error(
            py,
            "RemoteTimeoutError",
            format!(
                "no reply from server '{server}' on `{key}` within {timeout:?} s (the same \
                 request may be sent again: the server executes it at most once)"
            ),
        ),
        ClientError::NoServer { key } => remote_error(
            py,
            "NoServerError",
            format!(
                "no server answered on `{key}` via {endpoint} (server down, wrong prefix, or \
                 access denied)"
            ),
        ),
        ClientError::ServerLost { server } => remote_error(
            py,
            "ServerLostError",
            format!(
                "server '{server}' (via {endpoint}) is lost: its liveliness token \
                 disappeared, its sessions and their episodes are gone"
            ),
        ),
        ClientError::Untrusted(u) => remote_error(py, "UntrustedEndpointError", u.to_string()),
        e @ (ClientError::Zenoh(_) | ClientError::Protocol(_) | ClientError::InShard { .. }) => {
            remote_error(py, "RemoteError", format!("server '{server}': {e}"))
        }
    }
}

/// `num_envs` envs sharded over the servers behind some endpoints (one Zenoh client session
/// per endpoint): zenoh-bridge's `ShardedEnv`.
#[pyclass(name = "RemoteShards", module = "clutch_env._native")]
pub struct PyRemoteShards {
    clients: Vec<Client>,
    /// The endpoint of each shard's client.
    endpoints: Vec<String>,
    env: Option<ShardedEnv>,
    timeout: f64,
}

impl PyRemoteShards {
    fn env(&mut self, py: Python<'_>) -> PyResult<&mut ShardedEnv> {
        self.env.as_mut().ok_or_else(|| {
            remote_error(py, "RemoteError", "the remote environment is closed".into())
        })
    }

    fn endpoint(&self) -> String {
        self.endpoints.join(", ")
    }

    /// Runs `f` on the sharded env without the GIL; its error as the Python exception.
    fn run<T: Send>(
        &mut self,
        py: Python<'_>,
        f: impl FnOnce(&mut ShardedEnv) -> zenoh_bridge::client::Result<T> + Send,
    ) -> PyResult<T> {
        let (endpoint, timeout) = (self.endpoint(), self.timeout);
        let env = self.env(py)?;
        py.detach(|| f(env))
            .map_err(|e| to_py(py, e, &endpoint, timeout))
    }
}

/// A shard as Python sees it: `(server, session id, first env, number of envs, endpoint)`.
type ShardRow = (String, String, u64, usize, String);

/// The protocol version, the message types `(name, number)` and the error codes `(code,
/// name)`.
type CodeTables = (u16, Vec<(String, u8)>, Vec<(u16, String)>);

/// `(n, d)` observations as a float32 array.
fn obs_array(py: Python<'_>, obs: Vec<f32>, n: usize) -> PyResult<Bound<'_, PyAny>> {
    let d = obs.len().checked_div(n).unwrap_or(0);
    Ok(PyArray1::from_vec(py, obs).reshape([n, d])?.into_any())
}

#[pymethods]
impl PyRemoteShards {
    /// Connects to each of `endpoints` (a JSON5 `config_file` and the config keys of
    /// `config_keys_json` beneath, client mode unless they set `mode`), finds the servers
    /// under `prefix` (waiting up to `min(timeout, 5)` s for their liveliness tokens), keeps
    /// those of `servers` (in that order) if given, and opens `num_envs` envs with the
    /// options `config_json` over them (PROTOCOL.md § Sharding). Requests time out after
    /// `timeout` seconds.
    #[new]
    #[pyo3(signature = (endpoints, num_envs, config_json, servers, prefix, timeout, config_file = None, config_keys_json = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        endpoints: Vec<String>,
        num_envs: usize,
        config_json: &str,
        servers: Option<Vec<String>>,
        prefix: &str,
        timeout: f64,
        config_file: Option<PathBuf>,
        config_keys_json: Option<&str>,
    ) -> PyResult<Self> {
        use crate::error::IntoPyResult;
        if !(timeout.is_finite() && timeout > 0.0) {
            return Err(env_core::Error::input(
                "timeout",
                format!("{timeout}: seconds per request, must be > 0"),
            ))
            .py_result(py);
        }
        let config: serde_json::Value = serde_json::from_str(config_json)
            .map_err(|e| env_core::Error::input("config", e.to_string()))
            .py_result(py)?;
        let keys: serde_json::Map<String, serde_json::Value> = match config_keys_json {
            Some(text) => serde_json::from_str(text)
                .map_err(|e| env_core::Error::input("zenoh_config", e.to_string()))
                .py_result(py)?,
            None => Default::default(),
        };
        let wait = Duration::from_secs_f64(timeout);
        let mut clients = Vec::new();
        let mut found: Vec<(usize, String)> = Vec::new();
        for ep in &endpoints {
            let made = py.detach(|| {
                let cfg = client_config_from(config_file.as_deref(), &keys, &[ep])?;
                Client::new(cfg, prefix, wait)
            });
            let client = match made {
                Ok(c) => c,
                Err(ClientError::Zenoh(e)) => {
                    return Err(remote_error(
                        py,
                        "NoServerError",
                        format!("cannot connect to {ep}: {e}"),
                    ))
                }
                Err(e) => return Err(to_py(py, e, ep, timeout)),
            };
            let names = py
                .detach(|| client.discover(wait.min(Duration::from_secs(5))))
                .map_err(|e| to_py(py, e, ep, timeout))?;
            for name in names {
                let wanted = servers.as_ref().is_none_or(|s| s.contains(&name));
                if wanted && !found.iter().any(|(_, n)| *n == name) {
                    found.push((clients.len(), name));
                }
            }
            clients.push(client);
        }
        let close_all = |clients: &[Client]| clients.iter().for_each(Client::close);
        if let Some(wanted) = &servers {
            let missing: Vec<&String> = wanted
                .iter()
                .filter(|s| !found.iter().any(|(_, n)| n == *s))
                .collect();
            if !missing.is_empty() {
                close_all(&clients);
                return Err(remote_error(
                    py,
                    "NoServerError",
                    format!("servers {missing:?} not found behind {endpoints:?}"),
                ));
            }
            found.sort_by_key(|(_, n)| wanted.iter().position(|w| w == n));
        }
        if found.is_empty() {
            close_all(&clients);
            return Err(remote_error(
                py,
                "NoServerError",
                format!("no clutch-zenoh-server (prefix '{prefix}') behind {endpoints:?}"),
            ));
        }
        let list: Vec<(&Client, &str)> = found
            .iter()
            .map(|(c, n)| (&clients[*c], n.as_str()))
            .collect();
        let opened = py.detach(|| ShardedEnv::open(&list, num_envs, 0, config));
        let shard_endpoints = opened.as_ref().map_or_else(
            |_| Vec::new(),
            |env| {
                env.shards()
                    .iter()
                    .filter_map(|s| found.iter().find(|(_, n)| n == s.server()))
                    .map(|(c, _)| endpoints[*c].clone())
                    .collect()
            },
        );
        match opened {
            Ok(env) => Ok(Self {
                clients,
                endpoints: shard_endpoints,
                env: Some(env),
                timeout,
            }),
            Err(e) => {
                close_all(&clients);
                Err(to_py(py, e, &endpoints.join(", "), timeout))
            }
        }
    }

    /// Total number of envs.
    #[getter]
    fn num_envs(&mut self, py: Python<'_>) -> PyResult<usize> {
        Ok(self.env(py)?.num_envs())
    }

    /// Each shard: `(server, session id, first env, number of envs, endpoint)`.
    #[getter]
    fn shards(&mut self, py: Python<'_>) -> PyResult<Vec<ShardRow>> {
        let endpoints = self.endpoints.clone();
        Ok(self
            .env(py)?
            .shards()
            .iter()
            .zip(endpoints)
            .map(|(s, ep)| {
                (
                    s.server().to_string(),
                    s.id().to_string(),
                    s.stream_offset(),
                    s.num_envs(),
                    ep,
                )
            })
            .collect())
    }

    /// The spec of each shard's session (JSON texts; PROTOCOL.md § spec).
    fn spec_jsons(&mut self, py: Python<'_>) -> PyResult<Vec<String>> {
        Ok(self
            .env(py)?
            .shards()
            .iter()
            .map(|s| s.spec().to_string())
            .collect())
    }

    /// Whether the server of shard `k` is lost (its liveliness token disappeared; sticky).
    fn lost(&mut self, py: Python<'_>, k: usize) -> PyResult<bool> {
        let env = self.env(py)?;
        let shard = env
            .shards()
            .get(k)
            .ok_or_else(|| remote_error(py, "RemoteError", format!("no shard {k}")))?;
        Ok(py.detach(|| shard.server_lost()))
    }

    /// Resets the envs of `mask` (all without), env `i` reseeded from the stream
    /// `(seeds[i], stream_offset + i)` where given; every env's `(n, d)` observations.
    #[pyo3(signature = (seeds, mask, stream_offset))]
    fn reset_each<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Vec<Option<u64>>,
        mask: Option<Vec<bool>>,
        stream_offset: u64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let obs = self.run(py, |env| {
            env.reset_each(&seeds, mask.as_deref(), stream_offset)
        })?;
        let n = seeds.len();
        obs_array(py, obs, n)
    }

    /// Steps every env with `actions` (`num_envs × action_dim` entries, env by env); a dict
    /// of the step reply's arrays (`rewards`, `jerk`, `obs`, `terminated`, `truncated`,
    /// `reset_in_step`, and when present `base_current`, `clamp_load_ref`, `final_obs`) and
    /// `episodes`, the JSON text of the ended episodes (envs numbered in the whole vector),
    /// or `None`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray1<'py, f32>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let a = actions.as_slice()?.to_vec();
        let r = self.run(py, |env| env.step(&a))?;
        let out = PyDict::new(py);
        out.set_item("rewards", PyArray1::from_vec(py, r.rewards))?;
        out.set_item("jerk", PyArray1::from_vec(py, r.jerk))?;
        if let Some(b) = r.base_current {
            out.set_item("base_current", PyArray1::from_vec(py, b))?;
        }
        if let Some(c) = r.clamp_load_ref {
            out.set_item("clamp_load_ref", PyArray1::from_vec(py, c))?;
        }
        out.set_item("obs", obs_array(py, r.obs, r.n)?)?;
        if let Some(f) = r.final_obs {
            out.set_item("final_obs", obs_array(py, f, r.n)?)?;
        }
        out.set_item("terminated", PyArray1::from_vec(py, r.terminated))?;
        out.set_item("truncated", PyArray1::from_vec(py, r.truncated))?;
        out.set_item("reset_in_step", PyArray1::from_vec(py, r.reset_in_step))?;
        let episodes = (!r.infos.is_null()).then(|| r.infos["episodes"].to_string());
        out.set_item("episodes", episodes)?;
        Ok(out)
    }

    /// The state of every shard (JSON texts).
    fn snapshot(&mut self, py: Python<'_>) -> PyResult<Vec<String>> {
        self.run(py, ShardedEnv::snapshot)
    }

    /// Puts every shard back to its snapshot; the `(n, d)` observations there.
    fn restore<'py>(
        &mut self,
        py: Python<'py>,
        snapshots: Vec<String>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let obs = self.run(py, |env| env.restore(&snapshots))?;
        let n = self.env(py)?.num_envs();
        obs_array(py, obs, n)
    }

    /// Closes the sessions (best effort, each request within `min(timeout, 1)` s) and the
    /// Zenoh sessions; later calls raise `RemoteError`.
    fn close(&mut self, py: Python<'_>) {
        let env = self.env.take();
        let clients = std::mem::take(&mut self.clients);
        py.detach(|| {
            // Dropping a shard closes its session, waiting at most 1 s for the reply.
            drop(env);
            clients.iter().for_each(Client::close);
        });
    }
}

/// The protocol's code tables for the Python package: `(PROTOCOL_VERSION, {message type
/// name: number}, {error code: name})` (zenoh-bridge's `wire_codes!` tables).
#[pyfunction]
pub fn remote_codes() -> CodeTables {
    let types = MsgType::ALL
        .iter()
        .filter(|t| t.is_request() || **t == MsgType::Error)
        .map(|t| (t.name().to_string(), *t as u8))
        .collect();
    let errors = ErrorCode::ALL
        .iter()
        .map(|c| (*c as u16, c.name().to_string()))
        .collect();
    (VERSION, types, errors)
}

/// The endpoint of the default local deployment: the server's Unix-domain socket in a
/// directory only this user may enter (SECURITY.md § Deployments).
#[pyfunction]
pub fn remote_default_endpoint() -> String {
    zenoh_bridge::local::default_endpoint()
}
