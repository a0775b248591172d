//! The engagement environment, written once for every front end (Python, Zenoh, command line).
//!
//! # Episode
//! The last phase of a gearshift (MODEL.md §3): the new gear is engaged, the clutch open (or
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
//! `r = −(w_time·T·[not locked] + w_jerk·(j/10 m/s³)²·T + w_energy·ΔE/1 kJ)` per period `T`,
//! with `ΔE` the friction energy dissipated in the period, plus `+lock_bonus` on success,
//! `−failure_penalty` on failure and `−timeout_penalty` when the time limit comes before a
//! held lock-up (see [`RewardWeights`] for the defaults and why).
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

use crate::batch::{Batch, BatchSnapshot};
use crate::controller::{ControlInput, Controller, ControllerFactory, Sensors};
use crate::error::{Error, Result, Validator};
use crate::metrics::{EngagementMetrics, LockCriteria, MetricsAccumulator, Sample};
use crate::params::Params;
use crate::plant::{PlantModel, PlantState};
use crate::randomization::Randomization;
use crate::rng::{env_rng, EnvRng};
use crate::spec::{self, ObservationSet, Signal};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// How the action becomes a coil current.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ActionMode {
    /// The action is the (normalised) current.
    #[default]
    Direct,
    /// The action is added to the baseline controller's current.
    Residual,
}

/// Autoreset behaviour (Gymnasium's `AutoresetMode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum AutoReset {
    /// Reset on the step after the episode ended.
    #[default]
    NextStep,
    /// Reset in the step that ended the episode.
    SameStep,
    /// Never reset automatically.
    Disabled,
}

/// Sensor imperfections of the `sensors` observation (and of what the baseline sees).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct SensorModel {
    /// Standard deviation of white Gaussian noise on `x_c1` [m].
    pub position_noise: f64,
    /// Standard deviation on `p_2` [Pa].
    pub pressure_noise: f64,
    /// Standard deviation on `ω_e` and `ω_g` [rad/s].
    pub speed_noise: f64,
    /// Standard deviation on `i_c` [A].
    pub current_noise: f64,
    /// Quantisation step of `x_c1` [m] (0 = none).
    pub position_step: f64,
    /// Quantisation step of `p_2` [Pa].
    pub pressure_step: f64,
    /// Quantisation step of the speeds [rad/s].
    pub speed_step: f64,
    /// Delay of the measurements [control periods].
    pub delay: usize,
}

/// Weights of the per-step cost (see the module docs).
///
/// The defaults make the episode cost track the evaluation's composite cost
/// `t_eng/0.5 s + E/10 kJ + (j_rms/30 m/s³)²`-ish, and make not engaging at all (a timeout)
/// far costlier than any engagement, so that an agent cannot learn to avoid the jerk and the
/// heat of an engagement by leaving the clutch open.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardWeights {
    /// Per second of slipping [1/s]. Default 2.
    pub time: f64,
    /// Per kJ dissipated [1/kJ]. Default 0.1.
    pub energy: f64,
    /// Per second of (10 m/s³)² jerk. Default 0.11 (= 1 per second of (30 m/s³)²).
    pub jerk: f64,
    /// Added on a successful engagement. Default 2.
    pub lock_bonus: f64,
    /// Subtracted on a failure (stall, over-pressure, non-finite state). Default 10.
    pub failure_penalty: f64,
    /// Subtracted when the time limit ends an episode without a held lock-up. Default 10.
    pub timeout_penalty: f64,
}

impl Default for RewardWeights {
    fn default() -> Self {
        Self {
            time: 2.0,
            energy: 0.1,
            jerk: 0.11,
            lock_bonus: 2.0,
            failure_penalty: 10.0,
            timeout_penalty: 10.0,
        }
    }
}

/// Limits whose violation ends an episode as a failure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FailureLimits {
    /// Engine idle speed [rad/s]; below it the engine stalls. Default 80 (≈ 760 rpm).
    pub idle_speed: f64,
    /// Largest admissible chamber pressure [Pa]. Default 56e5 (1.25 × supply).
    pub max_pressure: f64,
}

impl Default for FailureLimits {
    fn default() -> Self {
        Self {
            idle_speed: 80.0,
            max_pressure: 56e5,
        }
    }
}

/// Every option of the environment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvConfig {
    /// Nominal plant and scenario (the baseline controllers are built on these).
    pub params: Params,
    /// Per-episode randomisation around `params` (none by default).
    pub randomization: Randomization,
    /// Control period [s]. Default 1e-3.
    pub control_period: f64,
    /// Episode time limit [s]. Default 1.5.
    pub time_limit: f64,
    /// Observation set. Default `sensors`.
    pub observation: ObservationSet,
    /// Sensor noise, quantisation, delay.
    pub sensors: SensorModel,
    /// Action mode. Default `direct`.
    pub action_mode: ActionMode,
    /// Residual scale [A per unit action]. Default 0.375 (a quarter of the current range).
    pub residual_scale: f64,
    /// Baseline controller of the residual mode. Default `backstepping`.
    pub residual_controller: String,
    /// Reward weights.
    pub reward: RewardWeights,
    /// Lock-up detection.
    pub lock: LockCriteria,
    /// Failure limits.
    pub limits: FailureLimits,
    /// Autoreset mode. Default `next_step`.
    pub autoreset: AutoReset,
    /// Worker threads for stepping (0 = one per core).
    pub threads: usize,
    /// Control periods per environment step (the action is held over them). Default 1.
    pub action_repeat: usize,
    /// Fixed plants: if not empty, env `i` always runs `fixed_plants[i % len]` instead of a
    /// draw from `randomization` (evaluation on a fixed scenario set; the residual baseline
    /// is still built on `params`).
    pub fixed_plants: Vec<Params>,
}

impl Default for EnvConfig {
    fn default() -> Self {
        Self {
            params: Params::default(),
            randomization: Randomization::default(),
            control_period: 1e-3,
            time_limit: 1.5,
            observation: ObservationSet::Sensors,
            sensors: SensorModel::default(),
            action_mode: ActionMode::Direct,
            residual_scale: 0.375,
            residual_controller: "backstepping".into(),
            reward: RewardWeights::default(),
            lock: LockCriteria::default(),
            limits: FailureLimits::default(),
            autoreset: AutoReset::NextStep,
            threads: 0,
            action_repeat: 1,
            fixed_plants: Vec::new(),
        }
    }
}

impl EnvConfig {
    /// Checks every option (parameters and randomisation included).
    pub fn validate(&self) -> Result<()> {
        self.params.validate()?;
        self.randomization.validate_against(&self.params)?;
        for (k, p) in self.fixed_plants.iter().enumerate() {
            p.validate()
                .map_err(|e| e.within(&format!("fixed_plants[{k}]")))?;
        }
        let mut v = Validator::new();
        v.within("control_period", self.control_period, 1e-5, 0.1);
        if !(1..=1000).contains(&self.action_repeat) {
            v.fail("action_repeat", self.action_repeat, "must lie in 1..=1000");
        }
        if v.finite("time_limit", self.time_limit) && self.time_limit < self.control_period {
            v.fail(
                "time_limit",
                self.time_limit,
                "must be at least one control period",
            );
        }
        v.scope("sensors", |v| {
            let s = &self.sensors;
            for (name, x) in [
                ("position_noise", s.position_noise),
                ("pressure_noise", s.pressure_noise),
                ("speed_noise", s.speed_noise),
                ("current_noise", s.current_noise),
                ("position_step", s.position_step),
                ("pressure_step", s.pressure_step),
                ("speed_step", s.speed_step),
            ] {
                v.non_negative(name, x);
            }
            if s.delay > 1000 {
                v.fail("delay", s.delay, "must be at most 1000 periods");
            }
        });
        v.non_negative("residual_scale", self.residual_scale);
        v.scope("reward", |v| {
            let r = &self.reward;
            for (name, x) in [
                ("time", r.time),
                ("energy", r.energy),
                ("jerk", r.jerk),
                ("lock_bonus", r.lock_bonus),
                ("failure_penalty", r.failure_penalty),
                ("timeout_penalty", r.timeout_penalty),
            ] {
                v.finite(name, x);
            }
        });
        v.scope("lock", |v| {
            v.positive("slip_threshold", self.lock.slip_threshold);
            v.non_negative("hold_time", self.lock.hold_time);
            v.non_negative("settle_time", self.lock.settle_time);
        });
        v.scope("limits", |v| {
            v.finite("idle_speed", self.limits.idle_speed);
            v.positive("max_pressure", self.limits.max_pressure);
        });
        v.finish()
    }

    /// Parses a JSON config (missing fields keep their defaults) and validates it.
    pub fn from_json(text: &str) -> Result<Self> {
        let c: Self = serde_json::from_str(text).map_err(|e| Error::Parse {
            what: "environment config".into(),
            message: e.to_string(),
        })?;
        c.validate()?;
        Ok(c)
    }

    /// The observation entries of this configuration.
    pub fn observation_signals(&self) -> Vec<Signal> {
        spec::observation_signals(self.observation, self.time_limit, self.params.line.modes)
    }
}

/// Why an episode failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[repr(u8)]
pub enum Failure {
    /// The engine fell below its idle speed.
    Stall = 1,
    /// The chamber pressure exceeded its limit.
    OverPressure = 2,
    /// The state became non-finite.
    NonFinite = 3,
}

/// What an ended episode reports (Gymnasium's final info).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpisodeSummary {
    /// Engagement metrics.
    pub metrics: EngagementMetrics,
    /// Whether it ended in a held, settled lock-up.
    pub success: bool,
    /// The failure, if any.
    pub failure: Option<Failure>,
    /// Undiscounted return.
    pub episode_return: f64,
    /// Number of steps.
    pub length: u64,
}

/// Complete, serialisable state of a [`VecEnv`] (see [`VecEnv::snapshot`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnvSnapshot {
    /// The configuration of the env it was taken from (a restore requires the same).
    pub config: EnvConfig,
    /// Plants and their states.
    pub batch: BatchSnapshot,
    slots: Vec<SlotSnapshot>,
}

/// Serialised [`Slot`]. `base_current` is NaN in direct mode, which JSON cannot hold: `None`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct SlotSnapshot {
    rng: EnvRng,
    metrics: MetricsAccumulator,
    controller: serde_json::Value,
    history: VecDeque<Sensors>,
    sensors: Sensors,
    episode_return: f64,
    length: u64,
    done: bool,
    action: f64,
    obs: Vec<f32>,
    final_obs: Vec<f32>,
    reward: f64,
    terminated: bool,
    truncated: bool,
    summary: Option<EpisodeSummary>,
    base_current: Option<f64>,
    #[serde(default)]
    base_clamp_load: Option<f64>,
    jerk: f64,
    reset_now: bool,
}

impl EnvSnapshot {
    /// Number of envs.
    pub fn num_envs(&self) -> usize {
        self.slots.len()
    }

    /// JSON text (floats round-trip exactly).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("snapshot serialises")
    }

    /// Parses JSON text.
    pub fn from_json(text: &str) -> Result<Self> {
        serde_json::from_str(text).map_err(|e| Error::Parse {
            what: "environment snapshot".into(),
            message: e.to_string(),
        })
    }
}

/// Per-env episode state.
struct Slot {
    /// Index of the env in the vector.
    index: usize,
    rng: EnvRng,
    metrics: MetricsAccumulator,
    controller: Option<Box<dyn Controller>>,
    history: VecDeque<Sensors>,
    sensors: Sensors,
    episode_return: f64,
    length: u64,
    /// The episode has ended and the env awaits a reset.
    done: bool,
    // Outputs of the last step.
    action: f64,
    obs: Vec<f32>,
    final_obs: Vec<f32>,
    reward: f64,
    terminated: bool,
    truncated: bool,
    summary: Option<EpisodeSummary>,
    base_current: f64,
    /// The baseline's clamp-load reference `n_cd` [N] of the last step (NaN without one).
    base_clamp_load: f64,
    jerk: f64,
    reset_now: bool,
}

/// A vector of N engagement environments stepped in one call.
pub struct VecEnv {
    config: EnvConfig,
    signals: Vec<Signal>,
    batch: Batch,
    slots: Vec<Slot>,
    obs: Vec<f32>,
    final_obs: Vec<f32>,
}

impl std::fmt::Debug for VecEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VecEnv")
            .field("num_envs", &self.num_envs())
            .finish()
    }
}

/// Read-only context shared by every env during a step.
struct Context<'a> {
    config: &'a EnvConfig,
    signals: &'a [Signal],
}

impl VecEnv {
    /// `num_envs` environments seeded from `seed`. `factory` builds the residual mode's
    /// baseline controller (required for [`ActionMode::Residual`]).
    pub fn new(
        config: EnvConfig,
        num_envs: usize,
        seed: u64,
        factory: Option<&dyn ControllerFactory>,
    ) -> Result<Self> {
        config.validate()?;
        if num_envs == 0 || num_envs > 1 << 20 {
            return Err(Error::input(
                "num_envs",
                format!("{num_envs}: must lie in 1..=1048576"),
            ));
        }
        let controllers: Vec<Option<Box<dyn Controller>>> = match config.action_mode {
            ActionMode::Direct => (0..num_envs).map(|_| None).collect(),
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
        let dim = signals.len();
        let batch = Batch::new(
            vec![config.params.clone(); num_envs],
            config.control_period,
            config.threads,
        )?;
        let slots = controllers
            .into_iter()
            .enumerate()
            .map(|(i, controller)| Slot {
                index: i,
                rng: env_rng(seed, i as u64),
                metrics: MetricsAccumulator::new(config.lock, config.control_period),
                controller,
                history: VecDeque::new(),
                sensors: Sensors::default(),
                episode_return: 0.0,
                length: 0,
                done: false,
                action: 0.0,
                obs: vec![0.0; dim],
                final_obs: vec![0.0; dim],
                reward: 0.0,
                terminated: false,
                truncated: false,
                summary: None,
                base_current: f64::NAN,
                base_clamp_load: f64::NAN,
                jerk: 0.0,
                reset_now: true,
            })
            .collect();
        let mut env = Self {
            config,
            signals,
            batch,
            slots,
            obs: vec![0.0; num_envs * dim],
            final_obs: vec![0.0; num_envs * dim],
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
        if let Some(m) = mask {
            if m.len() != self.num_envs() {
                return Err(Error::input(
                    "reset_mask",
                    format!(
                        "has {} entries, the vector has {} envs",
                        m.len(),
                        self.num_envs()
                    ),
                ));
            }
        }
        for (i, slot) in self.slots.iter_mut().enumerate() {
            let selected = mask.is_none_or(|m| m[i]);
            slot.reset_now = selected;
            if selected {
                if let Some(s) = seed {
                    slot.rng = env_rng(s, i as u64);
                }
            }
        }
        let ctx = Context {
            config: &self.config,
            signals: &self.signals,
        };
        self.batch
            .for_each_mut(&mut self.slots, |_, model, state, slot| {
                if slot.reset_now {
                    reset_env(&ctx, model, state, slot);
                    slot.reward = 0.0;
                    slot.terminated = false;
                    slot.truncated = false;
                    slot.summary = None;
                }
            });
        self.gather();
        Ok(&self.obs)
    }

    /// Restarts env `i`'s generator from the stream keyed by `(seed, stream)`, without
    /// resetting the env: its next [`VecEnv::reset`] without a seed draws from it.
    /// [`VecEnv::reset`] with a seed uses `stream = i`; a front end that gives each env its own
    /// seed, or runs env `i` of a vector as a batch of one, names the pair itself.
    pub fn reseed(&mut self, i: usize, seed: u64, stream: u64) -> Result<()> {
        let n = self.num_envs();
        let slot = self
            .slots
            .get_mut(i)
            .ok_or_else(|| Error::input("env", format!("index {i} is out of range (0..{n})")))?;
        slot.rng = env_rng(seed, stream);
        Ok(())
    }

    /// Steps every env with its action in `[-1, 1]` (values outside are clipped; NaN or
    /// infinity is rejected). On error nothing changes.
    pub fn step(&mut self, actions: &[f32]) -> Result<()> {
        if actions.len() != self.num_envs() {
            return Err(Error::input(
                "actions",
                format!(
                    "has {} entries, the vector has {} envs",
                    actions.len(),
                    self.num_envs()
                ),
            ));
        }
        if let Some(i) = actions.iter().position(|a| !a.is_finite()) {
            return Err(Error::input(
                "actions",
                format!("entry {i} is {}", actions[i]),
            ));
        }
        if self.config.autoreset == AutoReset::Disabled {
            if let Some(i) = self.slots.iter().position(|s| s.done) {
                return Err(Error::input(
                    "actions",
                    format!("env {i} has finished its episode: reset it (autoreset is disabled)"),
                ));
            }
        }
        for (slot, &a) in self.slots.iter_mut().zip(actions) {
            slot.action = f64::from(a).clamp(-1.0, 1.0);
        }
        let ctx = Context {
            config: &self.config,
            signals: &self.signals,
        };
        self.batch
            .for_each_mut(&mut self.slots, |_, model, state, slot| {
                step_env(&ctx, model, state, slot)
            });
        self.gather();
        Ok(())
    }

    fn gather(&mut self) {
        let dim = self.obs_dim();
        for (i, slot) in self.slots.iter().enumerate() {
            self.obs[i * dim..(i + 1) * dim].copy_from_slice(&slot.obs);
            if slot.terminated || slot.truncated {
                self.final_obs[i * dim..(i + 1) * dim].copy_from_slice(&slot.final_obs);
            }
        }
    }

    /// Observations of the last step or reset, `num_envs × obs_dim`, row-major.
    pub fn observations(&self) -> &[f32] {
        &self.obs
    }

    /// Final observations of the envs whose episode ended in the last step (rows of the other
    /// envs are stale), `num_envs × obs_dim`.
    pub fn final_observations(&self) -> &[f32] {
        &self.final_obs
    }

    /// Rewards of the last step.
    pub fn rewards(&self) -> impl Iterator<Item = f64> + '_ {
        self.slots.iter().map(|s| s.reward)
    }

    /// Terminated flags of the last step.
    pub fn terminated(&self) -> impl Iterator<Item = bool> + '_ {
        self.slots.iter().map(|s| s.terminated)
    }

    /// Truncated flags of the last step.
    pub fn truncated(&self) -> impl Iterator<Item = bool> + '_ {
        self.slots.iter().map(|s| s.truncated)
    }

    /// Summaries of the episodes that ended in the last step.
    pub fn summaries(&self) -> impl Iterator<Item = Option<&EpisodeSummary>> + '_ {
        self.slots.iter().map(|s| s.summary.as_ref())
    }

    /// Baseline currents of the last step (residual mode; NaN in direct mode).
    pub fn base_currents(&self) -> impl Iterator<Item = f64> + '_ {
        self.slots.iter().map(|s| s.base_current)
    }

    /// The baseline's clamp-load reference `n_cd` [N] of the last step (residual mode with a
    /// baseline that has one; NaN otherwise).
    pub fn base_clamp_loads(&self) -> impl Iterator<Item = f64> + '_ {
        self.slots.iter().map(|s| s.base_clamp_load)
    }

    /// Vehicle jerk of the last step [m/s³].
    pub fn jerks(&self) -> impl Iterator<Item = f64> + '_ {
        self.slots.iter().map(|s| s.jerk)
    }

    /// Clamp-load reference of each env's controller [N], if it has one.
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
                    rng: s.rng.clone(),
                    metrics: s.metrics.clone(),
                    controller: s
                        .controller
                        .as_ref()
                        .map_or(serde_json::Value::Null, |c| c.snapshot()),
                    history: s.history.clone(),
                    sensors: s.sensors,
                    episode_return: s.episode_return,
                    length: s.length,
                    done: s.done,
                    action: s.action,
                    obs: s.obs.clone(),
                    final_obs: s.final_obs.clone(),
                    reward: s.reward,
                    terminated: s.terminated,
                    truncated: s.truncated,
                    summary: s.summary,
                    base_current: (!s.base_current.is_nan()).then_some(s.base_current),
                    base_clamp_load: (!s.base_clamp_load.is_nan()).then_some(s.base_clamp_load),
                    jerk: s.jerk,
                    reset_now: s.reset_now,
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
        for (i, s) in snapshot.slots.iter().enumerate() {
            if s.obs.len() != dim || s.final_obs.len() != dim {
                return Err(Error::input(
                    "snapshot",
                    format!("env {i}: observations do not have {dim} entries"),
                ));
            }
        }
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
            slot.rng = s.rng.clone();
            slot.metrics = s.metrics.clone();
            slot.history = s.history.clone();
            slot.sensors = s.sensors;
            slot.episode_return = s.episode_return;
            slot.length = s.length;
            slot.done = s.done;
            slot.action = s.action;
            slot.obs.copy_from_slice(&s.obs);
            slot.final_obs.copy_from_slice(&s.final_obs);
            slot.reward = s.reward;
            slot.terminated = s.terminated;
            slot.truncated = s.truncated;
            slot.summary = s.summary;
            slot.base_current = s.base_current.unwrap_or(f64::NAN);
            slot.base_clamp_load = s.base_clamp_load.unwrap_or(f64::NAN);
            slot.jerk = s.jerk;
            slot.reset_now = s.reset_now;
        }
        for (i, slot) in self.slots.iter().enumerate() {
            self.obs[i * dim..(i + 1) * dim].copy_from_slice(&slot.obs);
            self.final_obs[i * dim..(i + 1) * dim].copy_from_slice(&slot.final_obs);
        }
        Ok(())
    }
}

/// Draws a new plant and scenario for one env and puts it at its initial state.
fn reset_env(ctx: &Context<'_>, model: &mut PlantModel, state: &mut PlantState, slot: &mut Slot) {
    let c = ctx.config;
    let params = if c.fixed_plants.is_empty() {
        c.randomization.draw(&c.params, &mut slot.rng)
    } else {
        c.fixed_plants[slot.index % c.fixed_plants.len()].clone()
    };
    // validate() at construction guarantees every draw and fixed plant is valid.
    *model = PlantModel::new(params, c.control_period).expect("validated randomisation");
    *state = model.initial_state();
    slot.metrics = MetricsAccumulator::new(c.lock, c.control_period);
    slot.metrics.start(state.omega_e, accel_of(model, state));
    slot.history.clear();
    slot.episode_return = 0.0;
    slot.length = 0;
    slot.done = false;
    slot.jerk = 0.0;
    slot.base_current = f64::NAN;
    slot.base_clamp_load = f64::NAN;
    slot.sensors = measure(c, state, &mut slot.rng, &mut slot.history);
    if let Some(ctrl) = slot.controller.as_mut() {
        ctrl.reset(&slot.sensors);
    }
    write_obs(ctx, model, state, &slot.sensors, &mut slot.obs);
}

fn accel_of(model: &PlantModel, s: &PlantState) -> f64 {
    model.params().driveline.tyre_radius * s.wheel_accel
}

/// Samples the sensors (noise, quantisation) and returns the delayed reading.
fn measure(
    c: &EnvConfig,
    s: &PlantState,
    rng: &mut EnvRng,
    history: &mut VecDeque<Sensors>,
) -> Sensors {
    let m = &c.sensors;
    let mut read = |v: f64, std: f64, step: f64| {
        let noisy = if std > 0.0 {
            v + std * standard_normal(rng)
        } else {
            v
        };
        if step > 0.0 {
            (noisy / step).round() * step
        } else {
            noisy
        }
    };
    let now = Sensors {
        t: s.t,
        x_c1: read(s.x_c1, m.position_noise, m.position_step),
        p_2: read(s.p_2, m.pressure_noise, m.pressure_step),
        omega_e: read(s.omega_e, m.speed_noise, m.speed_step),
        omega_g: read(s.omega_g, m.speed_noise, m.speed_step),
        i_c: read(s.i_c, m.current_noise, 0.0),
    };
    history.push_back(now);
    while history.len() > m.delay + 1 {
        history.pop_front();
    }
    // Until `delay` periods have passed, the oldest reading (the initial one) is repeated.
    let mut delayed = *history.front().expect("just pushed");
    delayed.t = s.t;
    delayed
}

/// Box-Muller: one standard normal draw.
fn standard_normal(rng: &mut EnvRng) -> f64 {
    let u1: f64 = 1.0 - rng.gen::<f64>();
    let u2: f64 = rng.gen::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

fn write_obs(
    ctx: &Context<'_>,
    model: &PlantModel,
    s: &PlantState,
    sensors: &Sensors,
    out: &mut [f32],
) {
    match ctx.config.observation {
        ObservationSet::Sensors => spec::write_sensor_observation(sensors, ctx.signals, out),
        ObservationSet::Full => {
            spec::write_full_observation(s, ctx.signals, model.params().line.modes, out)
        }
    }
}

fn step_env(ctx: &Context<'_>, model: &mut PlantModel, state: &mut PlantState, slot: &mut Slot) {
    let c = ctx.config;
    if slot.done {
        // NEXT_STEP autoreset (Disabled never gets here: step() refused it).
        reset_env(ctx, model, state, slot);
        slot.reward = 0.0;
        slot.terminated = false;
        slot.truncated = false;
        slot.summary = None;
        return;
    }
    let range = &model.params().solenoid;
    let (i_min, i_max) = (range.current_min, range.current_max);
    let w = &c.reward;
    let dt = c.control_period;
    let (mut cost, mut failure, mut success, mut finite) = (0.0, None, false, true);
    // The action is held for `action_repeat` control periods; the baseline of the residual
    // mode, the metrics and the sensors still run every period.
    for _ in 0..c.action_repeat {
        let current = match slot.controller.as_mut() {
            Some(ctrl) => {
                let full = (c.observation == ObservationSet::Full).then_some(&*state);
                let base = ctrl.current(&ControlInput {
                    sensors: &slot.sensors,
                    state: full,
                });
                slot.base_current = base;
                slot.base_clamp_load = ctrl.desired_clamp_load().unwrap_or(f64::NAN);
                base + c.residual_scale * slot.action
            }
            None => i_min + 0.5 * (slot.action + 1.0) * (i_max - i_min),
        };
        let energy_before = state.friction_loss;
        model.step(state, current);
        finite = state.is_finite();
        let locked_before = slot.metrics.lock_time().is_some();
        let sample = Sample {
            t: state.t,
            slip: state.omega_e - state.omega_c2,
            omega_e: state.omega_e,
            omega_w: state.omega_w,
            accel: accel_of(model, state),
            friction_energy: state.friction_loss,
            clamp_load: state.n_c,
            clamp_load_ref: slot
                .controller
                .as_ref()
                .and_then(|k| k.desired_clamp_load()),
        };
        let jerk = if finite {
            slot.metrics.push(&sample)
        } else {
            0.0
        };
        slot.jerk = jerk;
        cost += w.jerk * (jerk / 10.0).powi(2) * dt
            + w.energy * (state.friction_loss - energy_before) / 1e3;
        if !locked_before {
            cost += w.time * dt;
        }
        failure = if !finite {
            Some(Failure::NonFinite)
        } else if state.omega_e < c.limits.idle_speed {
            Some(Failure::Stall)
        } else if state.p_2 > c.limits.max_pressure {
            Some(Failure::OverPressure)
        } else {
            None
        };
        success = failure.is_none() && slot.metrics.settled();
        if finite {
            slot.sensors = measure(c, state, &mut slot.rng, &mut slot.history);
        }
        if success || failure.is_some() || state.t >= c.time_limit - 1e-9 {
            break;
        }
    }
    slot.length += 1;
    if success {
        cost -= w.lock_bonus;
    }
    if failure.is_some() {
        cost += w.failure_penalty;
    }
    let reward = if cost.is_finite() {
        -cost
    } else {
        -w.failure_penalty
    };
    slot.terminated = success || failure.is_some();
    slot.truncated = !slot.terminated && state.t >= c.time_limit - 1e-9;
    let reward = if slot.truncated && slot.metrics.lock_time().is_none() {
        reward - w.timeout_penalty
    } else {
        reward
    };
    slot.reward = reward;
    slot.episode_return += reward;
    if finite {
        write_obs(ctx, model, state, &slot.sensors, &mut slot.obs);
    } else {
        slot.obs.iter_mut().for_each(|o| *o = 0.0);
    }
    slot.summary = None;
    if slot.terminated || slot.truncated {
        slot.summary = Some(EpisodeSummary {
            metrics: slot.metrics.finish(),
            success,
            failure,
            episode_return: slot.episode_return,
            length: slot.length,
        });
        slot.final_obs.copy_from_slice(&slot.obs);
        match c.autoreset {
            AutoReset::SameStep => {
                // The outputs of this step outlive the reset (jerk and base current too: the
                // accessors report "the last step", as in the other modes).
                let outputs = (
                    slot.reward,
                    slot.terminated,
                    slot.truncated,
                    slot.summary,
                    slot.jerk,
                    slot.base_current,
                    slot.base_clamp_load,
                );
                reset_env(ctx, model, state, slot);
                (
                    slot.reward,
                    slot.terminated,
                    slot.truncated,
                    slot.summary,
                    slot.jerk,
                    slot.base_current,
                    slot.base_clamp_load,
                ) = outputs;
            }
            AutoReset::NextStep | AutoReset::Disabled => slot.done = true,
        }
    }
}
