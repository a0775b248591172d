//! A batch of N plants stepped together.
//!
//! Storage is struct-of-arrays: one contiguous `Vec<f64>` holding, for each value of
//! [`PlantState`] in storage order, a column of N entries, so that any signal of all envs is
//! one slice ([`Batch::column`]). Columns start an odd number of cache lines apart
//! (`column_stride`): at a stride of a multiple of 4 KiB (N = 512, 1024, 4096…) one env's
//! values would all fall into one set of the L1 cache. Each env keeps its own [`PlantModel`]
//! (own parameters), so a batch can hold N different randomised plants. Stepping runs over
//! chunks of [`MIN_CHUNK`] to [`MAX_CHUNK`] envs ([`chunk_len`]), in parallel with `rayon` on
//! the batch's own thread pool, or serially for a single thread or a small batch. Within a
//! chunk, the envs are taken four at a time, those whose chain was held in their last period
//! first (so that settled envs share a group that skips the chain, [`Chunk::step_plants`]), and
//! each four whose plants share their number of sub-steps, engine model and settling rule is
//! stepped in lanes (one env per lane, [`crate::numeric`]); the others one by one. Every env's
//! step depends only on its own model and state, and a lane computes what the env alone
//! computes, so results are bit-identical whatever the thread count, batch size or grouping.

use super::lane_group::{LaneGroup, LANES};
use super::model::PlantModel;
use super::settle::ChainStep;
use super::state::{check_state, PlantState};
use crate::error::{check_entries, Error, Result};
use crate::scenario::params::Params;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Fewest envs per parallel task ([`chunk_len`]).
pub const MIN_CHUNK: usize = 16;
/// Most envs per parallel task ([`chunk_len`]). A chunk runs each phase of a step (the env
/// logic before the plants, the plants, the logic after) over all its envs in turn, so its envs'
/// data should stay in the L2 cache.
pub const MAX_CHUNK: usize = 128;
const _: () = assert!(MIN_CHUNK % LANES == 0, "a chunk holds whole lane groups");
const _: () = assert!(
    MAX_CHUNK <= 128,
    "a chunk's stepped envs fit in a u128 mask"
);
/// Parallel tasks per thread, so that rayon can even out chunks of unequal cost.
const TASKS_PER_THREAD: usize = 4;

/// Envs per chunk for `n` envs on `threads` threads: four chunks per thread
/// (`TASKS_PER_THREAD`), whole lane groups, within [`MIN_CHUNK`]..=[`MAX_CHUNK`]. Larger
/// chunks group the envs whose chain is settled more fully: the lanes of a group skip the
/// chain's sub-steps only where all four settled, and a chunk groups only its own envs (in the
/// `step` bench, 26 % of the env-steps are settled; by its phase layout, chunks of 16 envs put
/// 82 % of them in groups that skip, chunks of 128 97 %; BENCHMARKS.md). The results do not
/// depend on it.
pub fn chunk_len(n: usize, threads: usize) -> usize {
    n.div_ceil(threads.max(1) * TASKS_PER_THREAD)
        .next_multiple_of(LANES)
        .clamp(MIN_CHUNK, MAX_CHUNK)
}

/// Entries from one column's start to the next for `n` envs: `n` rounded up to whole 64-byte
/// cache lines, and one line more where that count of lines is even. Reading or writing one
/// env's state touches one line of every column; an odd count of lines between columns spreads
/// these over the cache's sets. At a power-of-two stride of 4 KiB or more (N = 1024) they all
/// share one set of the 8-way L1, and every access missed it (cachegrind, `count_steps spread
/// 1024`: 115 of the 193 L1 misses per env-step, 37 with this stride; BENCHMARKS.md).
fn column_stride(n: usize) -> usize {
    const LINE: usize = 64 / std::mem::size_of::<f64>();
    let lines = n.div_ceil(LINE);
    LINE * (lines | 1)
}

/// N plants with their states.
pub struct Batch {
    models: Vec<PlantModel>,
    /// Lane group slot `g`: the group of the envs in the `g`-th four of its chunk's order
    /// (see [`Chunk::step_plants`]), built when first stepped and again when its envs or one
    /// of their models change; `None` if the models cannot share their sub-steps.
    groups: Vec<Option<LaneGroup<LANES>>>,
    /// Whether each env's last period held its settled chain ([`ChainStep::Held`]): how the
    /// chunk orders its envs into lane groups. Not part of the state: it decides which envs
    /// share instructions, never what they compute.
    held: Vec<bool>,
    /// Each chunk's slice: the order of its envs (indices within the chunk) in which they are
    /// taken into lane groups, kept from step to step ([`Chunk::step_plants`]).
    order: Vec<usize>,
    /// Column `k` of `n` entries starts at `k·stride` ([`column_stride`]).
    values: Vec<f64>,
    stride: usize,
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
        let stride = column_stride(n);
        let chunk = chunk_len(n, threads);
        let mut batch = Self {
            groups: vec![None; n / LANES],
            held: vec![false; n],
            order: (0..n).map(|i| i % chunk).collect(),
            models,
            values: vec![0.0; stride * PlantState::LEN],
            stride,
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
        let start = k * self.stride;
        &self.values[start..start + self.len()]
    }

    /// The named scalar (see [`PlantState::NAMES`]) for all envs.
    pub fn column(&self, name: &str) -> Result<&[f64]> {
        let k = PlantState::index_of(name)
            .ok_or_else(|| Error::input("name", format!("no state variable `{name}`")))?;
        Ok(self.column_at(k))
    }

    /// State of env `i`.
    pub fn state(&self, i: usize) -> PlantState {
        PlantState::read(|k| self.values[k * self.stride + i])
    }

    /// Overwrites the state of env `i`.
    pub fn set_state(&mut self, i: usize, s: &PlantState) {
        let stride = self.stride;
        s.write(|k, v| self.values[k * stride + i] = v);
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
        self.for_each_chunk(&mut extra, |chunk, currents| {
            chunk.step_plants(|_| true, |j| (currents[j], None), |_, _, _, _| {});
        });
        Ok(())
    }

    /// Runs `f(i, model, state, extra[i])` for every env and stores the states back, in
    /// parallel over chunks (`f` may replace the model, e.g. to reset with new parameters).
    /// One env at a time: for logic that does not step the plant (the vector's resets); a
    /// step that should run in lanes goes through [`Batch::for_each_chunk`].
    pub fn for_each_mut<T: Send>(
        &mut self,
        extra: &mut [T],
        f: impl Fn(usize, &mut PlantModel, &mut PlantState, &mut T) + Sync,
    ) {
        self.for_each_chunk(extra, |chunk, extra| {
            for (j, e) in extra.iter_mut().enumerate() {
                let mut s = chunk.state(j);
                f(chunk.first + j, &mut chunk.models[j], &mut s, e);
                chunk.set_state(j, &s);
            }
        });
    }

    /// Runs `f(chunk, extra[chunk's envs])` for every chunk of [`chunk_len`] envs, in parallel.
    ///
    /// This is the hook through which controllers and environment logic run inside the batch
    /// step at native speed, with the plants stepped in lanes ([`Chunk::step_plants`]).
    pub fn for_each_chunk<T: Send>(
        &mut self,
        extra: &mut [T],
        f: impl Fn(&mut Chunk<'_>, &mut [T]) + Sync,
    ) {
        assert_eq!(extra.len(), self.len(), "one extra entry per env");
        let n = self.len();
        let len = chunk_len(n, self.threads);
        // Split every column into chunks, then regroup: chunk c gets its slice of each column.
        let n_chunks = n.div_ceil(len);
        let mut views: Vec<Vec<&mut [f64]>> = (0..n_chunks)
            .map(|_| Vec::with_capacity(PlantState::LEN))
            .collect();
        for column in self.values.chunks_mut(self.stride) {
            for (c, piece) in column[..n].chunks_mut(len).enumerate() {
                views[c].push(piece);
            }
        }
        let mut groups = self.groups.chunks_mut(len / LANES);
        let chunks: Vec<_> = views
            .into_iter()
            .zip(self.models.chunks_mut(len))
            .zip(self.held.chunks_mut(len))
            .zip(self.order.chunks_mut(len))
            .enumerate()
            .map(|(c, (((view, models), held), order))| Chunk {
                first: c * len,
                view,
                models,
                groups: groups.next().unwrap_or_default(),
                held,
                order,
            })
            .zip(extra.chunks_mut(len))
            .collect();
        let run = |(mut chunk, extra): (Chunk<'_>, &mut [T])| f(&mut chunk, extra);
        match &self.pool {
            Some(pool) if n_chunks > 1 => pool.install(|| chunks.into_par_iter().for_each(run)),
            _ => chunks.into_iter().for_each(run),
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
            check_state(s, p).map_err(|e| match e {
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

/// The envs of one chunk of a batch: their models, states and lane groups.
pub struct Chunk<'a> {
    /// Index of the chunk's first env in the batch.
    pub first: usize,
    /// The chunk's slice of every state column.
    view: Vec<&'a mut [f64]>,
    /// The chunk's models (a closure may replace one, e.g. to reset with new parameters).
    pub models: &'a mut [PlantModel],
    /// The chunk's lane group slots (whole groups only; the remainder of the batch has none).
    groups: &'a mut [Option<LaneGroup<LANES>>],
    /// The chunk's slice of [`Batch`]'s last-period outcomes.
    held: &'a mut [bool],
    /// The chunk's order of its envs into lane groups.
    order: &'a mut [usize],
}

/// The state of env `j` of a chunk's columns.
fn state_at(view: &[&mut [f64]], j: usize) -> PlantState {
    PlantState::read(|k| view[k][j])
}

impl Chunk<'_> {
    /// Number of envs.
    pub fn len(&self) -> usize {
        self.models.len()
    }

    /// Whether the chunk is empty (never).
    pub fn is_empty(&self) -> bool {
        self.models.is_empty()
    }

    /// State of the chunk's env `j`.
    pub fn state(&self, j: usize) -> PlantState {
        state_at(&self.view, j)
    }

    /// Overwrites the state of the chunk's env `j`.
    pub fn set_state(&mut self, j: usize, s: &PlantState) {
        s.write(|k, v| self.view[k][j] = v);
    }

    /// The model of the chunk's env `j` and a reader of its state ([`Chunk::state`]), for a
    /// caller that may change the model and reads the state only sometimes.
    pub fn model_and_state(
        &mut self,
        j: usize,
    ) -> (&mut PlantModel, impl FnOnce() -> PlantState + '_) {
        let view = &self.view;
        (&mut self.models[j], move || state_at(view, j))
    }

    /// Steps one control period every env `j` with `active(j)`, under `input(j)` = (coil
    /// current \[A\], engine request \[N m\] or `None`: see [`PlantModel::step_with`]), then
    /// calls `after(j, model, state, chain)` for it (not in index order). The active envs are
    /// stepped in lane groups of four, the rest one by one; the results are the same bit for
    /// bit whatever the grouping. The envs whose chain was held in their last period are
    /// grouped first: a group skips the chain's sub-steps only where all four lanes settled
    /// (`SubStep::period`), so envs in different phases of their episodes (a vector env's
    /// autoresets) would otherwise seldom share a held period. The chunk's order is kept from
    /// step to step and mended by the fewest swaps: an env whose outcome changed trades places
    /// with one other, so two lane groups change members (and are built again), whatever the
    /// chunk's length.
    pub fn step_plants(
        &mut self,
        active: impl Fn(usize) -> bool,
        input: impl Fn(usize) -> (f64, Option<f64>),
        mut after: impl FnMut(usize, &PlantModel, &PlantState, ChainStep),
    ) {
        let held_count = self.held.iter().filter(|&&h| h).count();
        let (mut a, mut b) = (0, held_count);
        loop {
            while a < held_count && self.held[self.order[a]] {
                a += 1;
            }
            while b < self.len() && !self.held[self.order[b]] {
                b += 1;
            }
            // As many envs out of place on each side: both ends are reached together.
            if a == held_count || b == self.len() {
                break;
            }
            self.order.swap(a, b);
        }
        let mut order = [0; MAX_CHUNK];
        let mut count = 0;
        for &j in self.order.iter() {
            if active(j) {
                order[count] = j;
                count += 1;
            }
        }
        let mut stepped = 0u128;
        for (g, members) in order[..count].chunks_exact(LANES).enumerate() {
            let members: [usize; LANES] = std::array::from_fn(|l| members[l]);
            let models: [&PlantModel; LANES] = members.map(|j| &self.models[j]);
            let group = &mut self.groups[g];
            if !group.as_ref().is_some_and(|gr| gr.is_of(models)) {
                *group = LaneGroup::new(models);
            }
            let Some(group) = group.as_ref() else {
                continue;
            };
            let mut states: [PlantState; LANES] =
                members.map(|j| PlantState::read(|k| self.view[k][j]));
            let inputs: [(f64, Option<f64>); LANES] = members.map(&input);
            let chains = group.step(
                models,
                &mut states,
                inputs.map(|i| i.0),
                inputs.map(|i| i.1),
            );
            for (l, &j) in members.iter().enumerate() {
                states[l].write(|k, v| self.view[k][j] = v);
                self.held[j] = chains[l] == ChainStep::Held;
                after(j, models[l], &states[l], chains[l]);
                stepped |= 1 << j;
            }
        }
        for j in 0..self.len() {
            if stepped & (1 << j) != 0 || !active(j) {
                continue;
            }
            let mut s = self.state(j);
            let (i_c, request) = input(j);
            let chain = self.models[j].step_with(&mut s, i_c, request);
            self.set_state(j, &s);
            self.held[j] = chain == ChainStep::Held;
            after(j, &self.models[j], &s, chain);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_start_an_odd_number_of_cache_lines_apart() {
        for n in [1, 7, 8, 9, 64, 512, 1000, 1024, 4096] {
            let stride = column_stride(n);
            assert!(
                stride >= n && stride % 8 == 0 && (stride / 8) % 2 == 1,
                "{n}: {stride}"
            );
            assert!(
                stride <= n + 15,
                "{n}: at most one line more than whole lines"
            );
        }
        // Each column is its own `n` entries, and a state round-trips through them.
        let n = 1024;
        let mut batch = Batch::new(vec![Params::default(); n], 1e-3, 1).unwrap();
        let mut s = batch.state(n - 1);
        s.x_c1 = 1.25e-3;
        batch.set_state(n - 1, &s);
        let x = batch.column("x_c1").unwrap();
        assert_eq!(x.len(), n);
        assert_eq!(x[n - 1], 1.25e-3);
        assert!(x[..n - 1].iter().all(|&v| v == batch.state(0).x_c1));
        assert_eq!(batch.state(n - 1), s);
    }

    #[test]
    fn chunks_are_whole_lane_groups_four_per_thread_within_the_bounds() {
        assert_eq!(chunk_len(1, 1), MIN_CHUNK);
        assert_eq!(chunk_len(64, 2), MIN_CHUNK);
        assert_eq!(chunk_len(200, 2), 28);
        assert_eq!(chunk_len(1024, 2), 128);
        assert_eq!(chunk_len(1024, 1), MAX_CHUNK);
        assert_eq!(chunk_len(4096, 2), MAX_CHUNK);
        assert_eq!(chunk_len(100, 1), 28);
    }

    #[test]
    fn envs_held_in_their_last_period_share_the_first_lane_groups() {
        // Four chunks of 32 envs; the currents in turn, so that the envs settle at different
        // periods, spread over the index-aligned fours.
        let n = 128;
        let currents: Vec<f64> = (0..n).map(|j| [0.5, 0.0, 1.5, 0.75][j % 4]).collect();
        let mut batch = Batch::new(vec![Params::default(); n], 1e-3, 1).unwrap();
        let len = chunk_len(n, batch.threads);
        assert_eq!(len, 32);
        let (mut regrouped, mut held_groups) = (0, 0);
        let mut last_held = batch.held.clone();
        for _ in 0..1500 {
            let before = batch.held.clone();
            let last_order = batch.order.clone();
            batch.step(&currents).unwrap();
            for c in 0..n / len {
                let env = |k: usize| c * len + batch.order[c * len + k];
                let mut order: Vec<usize> = (0..len).map(env).collect();
                // The envs held in their last period come first, then the others.
                let held = (c * len..(c + 1) * len).filter(|&j| before[j]).count();
                assert!(order[..held].iter().all(|&j| before[j]));
                assert!(order[held..].iter().all(|&j| !before[j]));
                // Each fully held four is one lane group.
                for g in 0..held / LANES {
                    let models: [&PlantModel; 4] =
                        std::array::from_fn(|l| &batch.models[order[LANES * g + l]]);
                    let slot = &batch.groups[c * len / LANES + g];
                    assert!(slot.as_ref().is_some_and(|gr| gr.is_of(models)));
                    held_groups += 1;
                }
                // Mended by swaps: at most two places per env whose outcome changed.
                let changed = (c * len..(c + 1) * len)
                    .filter(|&j| before[j] != last_held[j])
                    .count();
                let moved = (0..len)
                    .filter(|&k| batch.order[c * len + k] != last_order[c * len + k])
                    .count();
                assert!(moved <= 2 * changed, "{moved} moved for {changed} changed");
                regrouped += usize::from(moved > 0);
                order.sort_unstable();
                assert!(order.iter().copied().eq(c * len..(c + 1) * len));
            }
            last_held = before;
        }
        assert!(held_groups > 1000, "{held_groups} held groups");
        assert!(regrouped >= 8, "{regrouped} chunks reordered");
    }
}
