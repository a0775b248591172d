//! One vector env sharded over sessions on several servers ([`ShardedEnv`], PROTOCOL.md
//! § Sharding).

use super::session::check_actions;
use super::{Client, ClientError, RemoteEnv, Result};
use crate::protocol::{self, StepReply};

/// `f` of `shard`, its error named by the shard's server ([`ClientError::InShard`]).
fn in_shard<T>(shard: &mut RemoteEnv, f: impl FnOnce(&mut RemoteEnv) -> Result<T>) -> Result<T> {
    let server = shard.server().to_string();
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
