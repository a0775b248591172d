//! A batch of N plants stepped together.
//!
//! Storage is struct-of-arrays: one contiguous `Vec<f64>` holding, for each value of
//! [`PlantState`] in storage order, a column of N entries, so that any signal of all envs is
//! one slice ([`Batch::column`]). Each env keeps its own [`PlantModel`] (own parameters), so a
//! batch can hold N different randomised plants. Stepping runs over chunks of
//! [`CHUNK`] envs, in parallel with `rayon` on the batch's own thread pool, or serially for a
//! single thread or a small batch. Every env's step depends only on its own model and state,
//! so results are bit-identical whatever the thread count.

use crate::error::{check_entries, Error, Result};
use crate::params::Params;
use crate::plant::{PlantModel, PlantState};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Envs per parallel task.
pub const CHUNK: usize = 16;

/// N plants with their states.
pub struct Batch {
    models: Vec<PlantModel>,
    values: Vec<f64>,
    control_period: f64,
    pool: Option<rayon::ThreadPool>,
    threads: usize,
}

impl std::fmt::Debug for Batch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Batch")
            .field("len", &self.len())
            .field("control_period", &self.control_period)
            .field("threads", &self.threads)
            .finish()
    }
}

/// Complete, serialisable state of a batch: parameters, control period and plant states.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BatchSnapshot {
    /// Control period \[s\].
    pub control_period: f64,
    /// Parameters of each env.
    pub params: Vec<Params>,
    /// State of each env.
    pub states: Vec<PlantState>,
}

impl Batch {
    /// A batch of `params.len()` plants at their initial states. `threads = 0` uses one
    /// thread per core; `threads = 1` steps serially.
    pub fn new(params: Vec<Params>, control_period: f64, threads: usize) -> Result<Self> {
        if params.is_empty() {
            return Err(Error::input("params", "a batch needs at least one env"));
        }
        let models = params
            .into_iter()
            .enumerate()
            .map(|(i, p)| {
                PlantModel::new(p, control_period).map_err(|e| e.within(&format!("env[{i}]")))
            })
            .collect::<Result<Vec<_>>>()?;
        Self::from_models(models, threads)
    }

    /// A batch of the given plants (one control period for all) at their initial states.
    pub fn from_models(models: Vec<PlantModel>, threads: usize) -> Result<Self> {
        let Some(first) = models.first() else {
            return Err(Error::input("params", "a batch needs at least one env"));
        };
        let control_period = first.control_period();
        if let Some(i) = models
            .iter()
            .position(|m| m.control_period() != control_period)
        {
            return Err(Error::input(
                "control_period",
                format!("plant {i} has another control period than plant 0"),
            ));
        }
        let threads = if threads == 0 {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        } else {
            threads
        };
        let pool = if threads > 1 {
            Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .map_err(|e| Error::input("threads", e.to_string()))?,
            )
        } else {
            None
        };
        let n = models.len();
        let mut batch = Self {
            models,
            values: vec![0.0; n * PlantState::LEN],
            control_period,
            pool,
            threads,
        };
        for i in 0..n {
            batch.reset(i);
        }
        Ok(batch)
    }

    /// Number of envs.
    pub fn len(&self) -> usize {
        self.models.len()
    }

    /// Whether the batch is empty (never, by construction).
    pub fn is_empty(&self) -> bool {
        self.models.is_empty()
    }

    /// Control period \[s\].
    pub fn control_period(&self) -> f64 {
        self.control_period
    }

    /// Worker threads used by [`Batch::step`].
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// The model of env `i`.
    pub fn model(&self, i: usize) -> &PlantModel {
        &self.models[i]
    }

    /// Column `k` (storage order of [`PlantState`]) for all envs.
    pub fn column_at(&self, k: usize) -> &[f64] {
        let n = self.len();
        &self.values[k * n..(k + 1) * n]
    }

    /// The named scalar (see [`PlantState::NAMES`]) for all envs.
    pub fn column(&self, name: &str) -> Result<&[f64]> {
        let k = PlantState::index_of(name)
            .ok_or_else(|| Error::input("name", format!("no state variable `{name}`")))?;
        Ok(self.column_at(k))
    }

    /// State of env `i`.
    pub fn state(&self, i: usize) -> PlantState {
        let n = self.len();
        PlantState::read(|k| self.values[k * n + i])
    }

    /// Overwrites the state of env `i`.
    pub fn set_state(&mut self, i: usize, s: &PlantState) {
        let n = self.len();
        s.write(|k, v| self.values[k * n + i] = v);
    }

    /// Puts env `i` back to its scenario's initial state.
    pub fn reset(&mut self, i: usize) {
        let s = self.models[i].initial_state();
        self.set_state(i, &s);
    }

    /// Replaces the parameters of env `i` (validated) and resets it.
    pub fn set_params(&mut self, i: usize, params: Params) -> Result<()> {
        self.models[i] = PlantModel::new(params, self.control_period)?;
        self.reset(i);
        Ok(())
    }

    /// Steps every env one control period with its coil current `currents[i]` \[A\]. The
    /// currents are checked first (length, finiteness); on error nothing changes.
    pub fn step(&mut self, currents: &[f64]) -> Result<()> {
        let n = self.len();
        check_entries("currents", currents, n, || {
            format!("the batch has {n} envs")
        })?;
        let mut extra = currents.to_vec();
        self.for_each_mut(&mut extra, |_, model, state, &mut i_c| {
            model.step(state, i_c);
        });
        Ok(())
    }

    /// Runs `f(i, model, state, extra[i])` for every env and stores the states back, in
    /// parallel over chunks (`f` may replace the model, e.g. to reset with new parameters).
    ///
    /// This is the hook through which controllers and environment logic run inside the batch
    /// step at native speed.
    pub fn for_each_mut<T: Send>(
        &mut self,
        extra: &mut [T],
        f: impl Fn(usize, &mut PlantModel, &mut PlantState, &mut T) + Sync,
    ) {
        assert_eq!(extra.len(), self.len(), "one extra entry per env");
        let n = self.len();
        let models = &mut self.models;
        // Split every column into chunks, then regroup: chunk c gets its slice of each column.
        let n_chunks = n.div_ceil(CHUNK);
        let mut views: Vec<Vec<&mut [f64]>> = (0..n_chunks)
            .map(|_| Vec::with_capacity(PlantState::LEN))
            .collect();
        for column in self.values.chunks_mut(n) {
            for (c, piece) in column.chunks_mut(CHUNK).enumerate() {
                views[c].push(piece);
            }
        }
        type Work<'a, T> = (
            usize,
            ((Vec<&'a mut [f64]>, &'a mut [T]), &'a mut [PlantModel]),
        );
        let run_chunk = |(c, ((mut view, extra), models)): Work<'_, T>| {
            for (j, (e, model)) in extra.iter_mut().zip(models.iter_mut()).enumerate() {
                let mut s = PlantState::read(|k| view[k][j]);
                f(c * CHUNK + j, model, &mut s, e);
                s.write(|k, v| view[k][j] = v);
            }
        };
        let work = views
            .into_iter()
            .zip(extra.chunks_mut(CHUNK))
            .zip(models.chunks_mut(CHUNK))
            .enumerate();
        match &self.pool {
            Some(pool) if n > CHUNK => {
                let work: Vec<_> = work.collect();
                pool.install(|| work.into_par_iter().for_each(run_chunk));
            }
            _ => work.for_each(run_chunk),
        }
    }

    /// The complete state, to resume later with [`Batch::restore`].
    pub fn snapshot(&self) -> BatchSnapshot {
        BatchSnapshot {
            control_period: self.control_period,
            params: self.models.iter().map(|m| m.params().clone()).collect(),
            states: (0..self.len()).map(|i| self.state(i)).collect(),
        }
    }

    /// Rebuilds a batch from a snapshot; it continues exactly as the original would have.
    pub fn restore(snapshot: &BatchSnapshot, threads: usize) -> Result<Self> {
        if snapshot.states.len() != snapshot.params.len() {
            return Err(Error::input(
                "snapshot.states",
                format!(
                    "has {} states for {} parameter sets",
                    snapshot.states.len(),
                    snapshot.params.len()
                ),
            ));
        }
        if let Some(i) = snapshot.states.iter().position(|s| !s.is_finite()) {
            return Err(Error::input(
                "snapshot.states",
                format!("state {i} holds a non-finite value"),
            ));
        }
        let mut batch = Self::new(snapshot.params.clone(), snapshot.control_period, threads)?;
        // Each state as a new one would be: within the plant's plausible ranges.
        for (i, (s, p)) in snapshot.states.iter().zip(&snapshot.params).enumerate() {
            crate::plausible::check_state(s, p).map_err(|e| match e {
                Error::InvalidInput { field, reason } => {
                    Error::input(format!("snapshot.states[{i}].{field}"), reason)
                }
                other => other,
            })?;
        }
        for (i, s) in snapshot.states.iter().enumerate() {
            batch.set_state(i, s);
        }
        Ok(batch)
    }
}

impl BatchSnapshot {
    /// JSON text (floats round-trip exactly).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("snapshot serialises")
    }

    /// Parses JSON text.
    pub fn from_json(text: &str) -> Result<Self> {
        serde_json::from_str(text).map_err(|e| Error::Parse {
            what: "batch snapshot".into(),
            message: e.to_string(),
        })
    }
}
