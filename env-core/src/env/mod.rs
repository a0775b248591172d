//! The engagement environment, written once for every front end (Python, Zenoh, command line).
//!
//! # Episode
//! The last phase of a gearshift (docs/MODEL.md §3): the new gear is engaged, the clutch open (or
//! pre-filled at the kiss point), flywheel and disc at different speeds. Each episode draws a
//! plant and a scenario from [`EnvConfig::randomization`] with the env's own generator.
//! It ends:
//! - **terminated, success**: lock-up held for `lock.hold_time`, then the settle window
//!   `lock.settle_time` has been seen (so that shuffle is scored);
//! - **terminated, failure** ([`Failure`]): engine stall below `limits.idle_speed`, chamber
//!   pressure above `limits.max_pressure`, or a non-finite state;
//! - **truncated**: at `time_limit`.
//!
//! # Action
//! One entry in `[-1, 1]` per env. `direct`: `i_c = i_min + (a + 1)/2·(i_max − i_min)`.
//! `residual`: `i_c = i_base + residual_scale·a`, where `i_base` is the baseline controller's
//! command (reported in the step info). Both are clipped to `[i_min, i_max]`.
//!
//! # Reward
//! Minus the engagement cost `J` ([`crate::metrics`]) spread over the episode: each step is
//! rewarded with minus the increment of the running cost, and the step that ends a failed
//! episode with minus the failure charge as well, so that with the default weights the
//! episode return equals `−J` of the episode summary (see [`RewardWeights`] and the
//! `reward` module).
//!
//! # Autoreset
//! [`AutoReset::NextStep`] (Gymnasium's default): the step after an episode ended resets that
//! env and returns its first observation with reward 0 (the action is ignored).
//! [`AutoReset::SameStep`]: the env resets in the step that ended it; the final observation
//! and summary are reported beside the new first observation. [`AutoReset::Disabled`]:
//! finished envs must be reset with [`VecEnv::reset`] and a mask before stepping again.
//!
//! # Snapshots
//! [`VecEnv::snapshot`] captures everything a step depends on (plants, per-env generators,
//! metrics accumulators, sensor histories, controllers, the outputs of the last step);
//! [`VecEnv::restore`] puts an env of the same configuration back there, and it continues
//! bit for bit as the original would have.

mod action;
mod config;
pub mod controller;
mod outputs;
mod reward;
pub mod sensors;
mod signal;
mod slot;
mod snapshot;
pub mod spec;

pub use action::ActionMap;
pub use config::{
    check_list_lengths, with_task_preset, ActionMode, AutoReset, EnvConfig, MAX_CONFIG_LIST,
    MAX_FIXED_PLANTS, MAX_THREADS,
};
pub use outputs::{EpisodeSummary, StepOutputs};
pub use reward::{Credit, Failure, FailureLimits, RewardWeights};
pub use sensors::{SensorModel, Sensors};
pub use snapshot::EnvSnapshot;

use crate::error::{check_entries, Error, Result};
use crate::plant::batch::Batch;
use crate::plant::PlantModel;
use crate::rng::env_rng;
use controller::ControllerFactory;
use outputs::Columns;
use slot::{Context, Slot, SlotState};
use snapshot::SlotSnapshot;
use spec::{ObservationSet, Signal};

/// Largest number of envs of one vector.
pub const MAX_ENVS: usize = 1 << 20;

/// Which envs a reset reseeds, and from which seeds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Seeds<'a> {
    /// No reseeding: every env goes on with its own generator.
    Keep,
    /// Every selected env restarts from this seed.
    All(u64),
    /// Selected env `i` restarts from `seeds[i]`, or goes on with its own where `None`
    /// (one entry per env).
    Each(&'a [Option<u64>]),
}

impl Seeds<'_> {
    fn of(&self, i: usize) -> Option<u64> {
        match self {
            Seeds::Keep => None,
            Seeds::All(s) => Some(*s),
            Seeds::Each(list) => list[i],
        }
    }
}

/// A vector of N engagement environments stepped in one call.
pub struct VecEnv {
    config: EnvConfig,
    signals: Vec<Signal>,
    action_signals: Vec<Signal>,
    /// Storage indices of the full observation's entries (empty for the sensor set).
    full_index: Vec<usize>,
    batch: Batch,
    slots: Vec<Slot>,
    columns: Columns,
}

impl std::fmt::Debug for VecEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VecEnv")
            .field("num_envs", &self.num_envs())
            .finish()
    }
}

impl VecEnv {
    /// `num_envs` environments seeded from `seed`: env `i` draws from the stream `(seed, i)`.
    /// `factory` builds the residual mode's baseline controller (required for
    /// [`ActionMode::Residual`]).
    pub fn new(
        config: EnvConfig,
        num_envs: usize,
        seed: u64,
        factory: Option<&dyn ControllerFactory>,
    ) -> Result<Self> {
        Self::new_at(config, num_envs, seed, 0, factory)
    }

    /// Like [`VecEnv::new`], as envs `stream_offset..` of a larger vector: env `i` draws from
    /// the stream `(seed, stream_offset + i)` (a shard of a sharded vector). The
    /// configuration is validated here, once; episode resets reuse the validated plants.
    pub fn new_at(
        config: EnvConfig,
        num_envs: usize,
        seed: u64,
        stream_offset: u64,
        factory: Option<&dyn ControllerFactory>,
    ) -> Result<Self> {
        if num_envs == 0 || num_envs > MAX_ENVS {
            return Err(Error::input(
                "num_envs",
                format!("{num_envs}: must lie in 1..={MAX_ENVS}"),
            ));
        }
        config.validate()?;
        let controllers: Vec<_> = match config.action_mode {
            ActionMode::Direct | ActionMode::Coordinated => (0..num_envs).map(|_| None).collect(),
            ActionMode::Residual => {
                let f = factory.ok_or_else(|| {
                    Error::input(
                        "action_mode",
                        "residual mode needs a baseline controller factory",
                    )
                })?;
                (0..num_envs)
                    .map(|_| f.build(&config.params, config.control_period).map(Some))
                    .collect::<Result<_>>()?
            }
        };
        let signals = config.observation_signals();
        let full_index = match config.observation {
            ObservationSet::Full => spec::state_indices(&signals),
            ObservationSet::Sensors => Vec::new(),
        };
        let dim = signals.len();
        let nominal = PlantModel::from_validated(config.params.clone(), config.control_period);
        let batch = Batch::from_models(vec![nominal; num_envs], config.threads)?;
        let slots = controllers
            .into_iter()
            .enumerate()
            .map(|(i, controller)| Slot {
                index: i,
                state: SlotState::new(
                    env_rng(seed, stream_offset.wrapping_add(i as u64)),
                    &config,
                    dim,
                ),
                controller,
                progress: Default::default(),
            })
            .collect();
        let mut env = Self {
            action_signals: config.action_signals(),
            config,
            signals,
            full_index,
            batch,
            slots,
            columns: Columns::new(num_envs, dim),
        };
        env.reset(None, None)?;
        Ok(env)
    }

    /// Number of envs.
    pub fn num_envs(&self) -> usize {
        self.slots.len()
    }

    /// The configuration.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// The observation entries.
    pub fn signals(&self) -> &[Signal] {
        &self.signals
    }

    /// The action entries (one per action dimension).
    pub fn action_signals(&self) -> &[Signal] {
        &self.action_signals
    }

    /// Observation length.
    pub fn obs_dim(&self) -> usize {
        self.signals.len()
    }

    /// The plants (read-only: states, models, columns).
    pub fn batch(&self) -> &Batch {
        &self.batch
    }

    /// Resets the envs selected by `mask` (all if `None`); with `seed`, each selected env `i`
    /// restarts its generator from `(seed, i)`. Returns the observations of all envs.
    pub fn reset(&mut self, seed: Option<u64>, mask: Option<&[bool]>) -> Result<&[f32]> {
        let seeds = seed.map_or(Seeds::Keep, Seeds::All);
        self.reset_with(seeds, mask, 0)
    }

    /// Resets the envs selected by `mask` (all if `None`): each selected env `i` with a seed
    /// in `seeds` restarts its generator from the stream `(seed, stream_offset + i)`, then
    /// every selected env starts a new episode. (`stream_offset = k` makes env `i` stand for
    /// env `k + i` of a larger vector.) Checked first: on error nothing changes. Returns the
    /// observations of all envs.
    pub fn reset_with(
        &mut self,
        seeds: Seeds<'_>,
        mask: Option<&[bool]>,
        stream_offset: u64,
    ) -> Result<&[f32]> {
        let n = self.num_envs();
        if let Some(m) = mask {
            if m.len() != n {
                return Err(Error::input(
                    "reset_mask",
                    format!("has {} entries, the vector has {n} envs", m.len()),
                ));
            }
        }
        if let Seeds::Each(list) = seeds {
            if list.len() != n {
                return Err(Error::input(
                    "seed",
                    format!("has {} entries, the vector has {n} envs", list.len()),
                ));
            }
        }
        for (i, slot) in self.slots.iter_mut().enumerate() {
            let selected = mask.is_none_or(|m| m[i]);
            slot.state.reset_now = selected;
            if let (true, Some(s)) = (selected, seeds.of(i)) {
                slot.state.rng = env_rng(s, stream_offset.wrapping_add(i as u64));
            }
        }
        let ctx = Context {
            config: &self.config,
            signals: &self.signals,
            full_index: &self.full_index,
        };
        self.batch
            .for_each_mut(&mut self.slots, |_, model, state, slot| {
                if slot.state.reset_now {
                    slot.reset(&ctx, model, state);
                }
            });
        self.gather();
        Ok(&self.columns.obs)
    }

    /// Restarts env `i`'s generator from the stream keyed by `(seed, stream)`, without
    /// resetting the env: its next [`VecEnv::reset`] without a seed draws from it.
    pub fn reseed(&mut self, i: usize, seed: u64, stream: u64) -> Result<()> {
        let n = self.num_envs();
        let slot = self
            .slots
            .get_mut(i)
            .ok_or_else(|| Error::input("env", format!("index {i} is out of range (0..{n})")))?;
        slot.state.rng = env_rng(seed, stream);
        Ok(())
    }

    /// Steps every env with its action in `[-1, 1]` (`[-action_bound, action_bound]` in
    /// residual mode; values outside are clipped; NaN or infinity is rejected):
    /// `num_envs × action_dim` entries, row-major (one per env, two in `coordinated` mode).
    /// On error nothing changes.
    pub fn step(&mut self, actions: &[f32]) -> Result<()> {
        let dim = self.config.action_mode.dim();
        let n = self.num_envs();
        check_entries("actions", actions, n * dim, || {
            format!("the vector has {n} envs × {dim} action entries")
        })?;
        if self.config.autoreset == AutoReset::Disabled {
            if let Some(i) = self.slots.iter().position(|s| s.state.done) {
                return Err(Error::input(
                    "actions",
                    format!("env {i} has finished its episode: reset it (autoreset is disabled)"),
                ));
            }
        }
        let bound = self.config.action_bound;
        for (slot, a) in self.slots.iter_mut().zip(actions.chunks(dim)) {
            slot.state.action = f64::from(a[0]).clamp(-bound, bound);
            if dim == 2 {
                slot.state.engine_action = f64::from(a[1]).clamp(-1.0, 1.0);
            }
        }
        let ctx = Context {
            config: &self.config,
            signals: &self.signals,
            full_index: &self.full_index,
        };
        let repeat = self.config.action_repeat;
        self.batch.for_each_chunk(&mut self.slots, |chunk, slots| {
            // Which envs run periods in this step, and which are still in their step.
            let mut stepping = vec![false; slots.len()];
            // A state is read out of the columns where a slot uses it and goes back only where
            // a slot changed it (a reset).
            for (j, slot) in slots.iter_mut().enumerate() {
                let (model, state) = chunk.model_and_state(j);
                match slot.begin_step(&ctx, model, state) {
                    Some(reset) => chunk.set_state(j, &reset),
                    None => stepping[j] = true,
                }
            }
            let mut running = stepping.clone();
            let mut inputs = vec![(0.0, None); slots.len()];
            for _ in 0..repeat {
                if !running.contains(&true) {
                    break;
                }
                for (j, slot) in slots.iter_mut().enumerate() {
                    if running[j] {
                        inputs[j] = slot.control(&ctx, &chunk.models[j], || chunk.state(j));
                    }
                }
                let active = running.clone();
                chunk.step_plants(
                    |j| active[j],
                    |j| inputs[j],
                    |j, model, state, _| running[j] = slots[j].after_period(&ctx, model, state),
                );
            }
            for (j, slot) in slots.iter_mut().enumerate() {
                if stepping[j] {
                    let mut state = chunk.state(j);
                    if slot.finish_step(&ctx, &mut chunk.models[j], &mut state) {
                        chunk.set_state(j, &state);
                    }
                }
            }
        });
        self.gather();
        Ok(())
    }

    /// Copies every env's outputs into the columns of [`VecEnv::outputs`].
    fn gather(&mut self) {
        for (i, slot) in self.slots.iter().enumerate() {
            let st = &slot.state;
            self.columns.put(i, &st.last, &st.obs, &st.final_obs);
        }
    }

    /// The outputs of the last step (or reset) of every env, as columns.
    pub fn outputs(&self) -> StepOutputs<'_> {
        self.columns.view(
            self.obs_dim(),
            self.config.action_mode == ActionMode::Residual,
        )
    }

    /// Observations of the last step or reset, `num_envs × obs_dim`, row-major.
    pub fn observations(&self) -> &[f32] {
        &self.columns.obs
    }

    /// Final observations of the envs whose episode ended in the last step (rows of the other
    /// envs are stale), `num_envs × obs_dim`.
    pub fn final_observations(&self) -> &[f32] {
        &self.columns.final_obs
    }

    /// Rewards of the last step.
    pub fn rewards(&self) -> impl Iterator<Item = f64> + '_ {
        self.columns.rewards.iter().copied()
    }

    /// Terminated flags of the last step.
    pub fn terminated(&self) -> impl Iterator<Item = bool> + '_ {
        self.columns.terminated.iter().copied()
    }

    /// Truncated flags of the last step.
    pub fn truncated(&self) -> impl Iterator<Item = bool> + '_ {
        self.columns.truncated.iter().copied()
    }

    /// Summaries of the episodes that ended in the last step.
    pub fn summaries(&self) -> impl Iterator<Item = Option<&EpisodeSummary>> + '_ {
        self.columns.summaries.iter().map(Option::as_ref)
    }

    /// Baseline currents of the last step (residual mode; NaN in direct mode).
    pub fn base_currents(&self) -> impl Iterator<Item = f64> + '_ {
        self.columns.base_current.iter().copied()
    }

    /// The baseline's clamp-load reference `n_cd` \[N\] of the last step (residual mode with a
    /// baseline that has one; NaN otherwise).
    pub fn base_clamp_loads(&self) -> impl Iterator<Item = f64> + '_ {
        self.columns.clamp_load_ref.iter().copied()
    }

    /// Vehicle jerk of the last step \[m/s³\].
    pub fn jerks(&self) -> impl Iterator<Item = f64> + '_ {
        self.columns.jerk.iter().copied()
    }

    /// Clamp-load reference of each env's controller \[N\], if it has one.
    pub fn clamp_load_refs(&self) -> impl Iterator<Item = Option<f64>> + '_ {
        self.slots
            .iter()
            .map(|s| s.controller.as_ref().and_then(|c| c.desired_clamp_load()))
    }

    /// The complete state, to resume later with [`VecEnv::restore`].
    pub fn snapshot(&self) -> EnvSnapshot {
        EnvSnapshot {
            config: self.config.clone(),
            batch: self.batch.snapshot(),
            slots: self
                .slots
                .iter()
                .map(|s| SlotSnapshot {
                    state: s.state.clone(),
                    controller: s
                        .controller
                        .as_ref()
                        .map_or(serde_json::Value::Null, |c| c.snapshot()),
                })
                .collect(),
        }
    }

    /// Puts the env back to `snapshot`, taken from an env of the same configuration and size;
    /// it then continues exactly as the original did (observations and last-step outputs
    /// included). Everything is checked first: on error nothing changes. A snapshot taken
    /// while a plant state is non-finite (a `non_finite` failure awaiting its reset) cannot be
    /// restored.
    pub fn restore(&mut self, snapshot: &EnvSnapshot) -> Result<()> {
        if snapshot.config != self.config {
            return Err(Error::input(
                "snapshot.config",
                "differs from the configuration of this environment",
            ));
        }
        let n = self.num_envs();
        let dim = self.obs_dim();
        if snapshot.slots.len() != n || snapshot.batch.params.len() != n {
            return Err(Error::input(
                "snapshot",
                format!(
                    "holds {} envs ({} plants), this environment has {n}",
                    snapshot.slots.len(),
                    snapshot.batch.params.len()
                ),
            ));
        }
        if snapshot.batch.control_period != self.config.control_period {
            return Err(Error::input(
                "snapshot.batch.control_period",
                "differs from the configuration",
            ));
        }
        snapshot.check_slots(&self.config, dim)?;
        let batch = Batch::restore(&snapshot.batch, self.config.threads)?;
        // Controllers last: roll back those already restored if one refuses.
        let previous: Vec<serde_json::Value> = self
            .slots
            .iter()
            .map(|s| {
                s.controller
                    .as_ref()
                    .map_or(serde_json::Value::Null, |c| c.snapshot())
            })
            .collect();
        for i in 0..n {
            if let Some(c) = self.slots[i].controller.as_mut() {
                if let Err(e) = c.restore(&snapshot.slots[i].controller) {
                    for (slot, old) in self.slots[..i].iter_mut().zip(&previous) {
                        if let Some(c) = slot.controller.as_mut() {
                            c.restore(old)
                                .expect("a controller restores its own snapshot");
                        }
                    }
                    return Err(Error::input(
                        "snapshot",
                        format!("env {i}: controller: {e}"),
                    ));
                }
            }
        }
        self.batch = batch;
        for (slot, s) in self.slots.iter_mut().zip(&snapshot.slots) {
            slot.state = s.state.clone();
        }
        self.gather();
        // Every final-observation row, not only those of the envs that ended: the restored
        // env reports exactly what the original held.
        for (i, slot) in self.slots.iter().enumerate() {
            self.columns.final_obs[i * dim..(i + 1) * dim].copy_from_slice(&slot.state.final_obs);
        }
        Ok(())
    }
}
