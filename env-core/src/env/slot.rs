//! One env of the vector: its episode state ([`SlotState`], serialisable, so that a
//! snapshot is a copy) and the episode rules run inside the batch step: reset, the action
//! map, reward, termination and autoreset.

use super::action::ActionMap;
use super::config::{ActionMode, AutoReset, EnvConfig};
use super::controller::{ControlInput, Controller};
use super::outputs::{EpisodeSummary, StepRow};
use super::reward::{Credit, Failure, StepEnd};
use super::sensors::{self, Sensors};
use super::spec::{self, ObservationSet, Signal};
use crate::metrics::{CostWeights, MetricsAccumulator, Sample};
use crate::plant::{PlantModel, PlantState};
use crate::rng::EnvRng;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Everything of an env's episode but the plant and the controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct SlotState {
    pub rng: EnvRng,
    pub metrics: MetricsAccumulator,
    /// Past readings for the sensor delay (the newest last).
    pub history: VecDeque<Sensors>,
    /// The delayed reading the observation and the baseline see.
    pub sensors: Sensors,
    pub episode_return: f64,
    /// The running cost `J_k` of the episode at the end of the last step (the reward's
    /// increments are its differences).
    #[serde(default)]
    pub running_cost: f64,
    pub length: u64,
    /// The episode has ended and the env awaits a reset.
    pub done: bool,
    /// The action of the step being run, clipped to `[-1, 1]`.
    pub action: f64,
    /// The engine entry of a coordinated action, clipped to `[-1, 1]`.
    #[serde(default)]
    pub engine_action: f64,
    pub obs: Vec<f32>,
    pub final_obs: Vec<f32>,
    /// Outputs of the last step.
    pub last: StepRow,
    /// Selected by the reset in progress.
    pub reset_now: bool,
}

/// One env: its index in the vector, its state and its residual baseline.
pub(crate) struct Slot {
    pub index: usize,
    pub state: SlotState,
    pub controller: Option<Box<dyn Controller>>,
    /// The step in progress.
    pub progress: Progress,
}

/// What the periods of the step in progress found so far.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Progress {
    /// The coil current of the last period \[A\].
    current: f64,
    failure: Option<Failure>,
    success: bool,
    finite: bool,
}

/// Read-only context shared by every env during a step.
pub(crate) struct Context<'a> {
    pub config: &'a EnvConfig,
    pub signals: &'a [Signal],
    /// Storage indices of the full observation's entries (empty for the sensor set).
    pub full_index: &'a [usize],
}

impl SlotState {
    /// A fresh state for observations of `dim` entries (the env resets it before use).
    pub fn new(rng: EnvRng, config: &EnvConfig, dim: usize) -> Self {
        Self {
            rng,
            metrics: MetricsAccumulator::new(config.lock, config.control_period),
            history: VecDeque::new(),
            sensors: Sensors::default(),
            episode_return: 0.0,
            running_cost: 0.0,
            length: 0,
            done: false,
            action: 0.0,
            engine_action: 0.0,
            obs: vec![0.0; dim],
            final_obs: vec![0.0; dim],
            last: StepRow::default(),
            reset_now: true,
        }
    }
}

impl Slot {
    /// Draws a new plant and scenario and puts the env at its initial state.
    pub fn reset(&mut self, ctx: &Context<'_>, model: &mut PlantModel, state: &mut PlantState) {
        let c = ctx.config;
        let st = &mut self.state;
        let params = if c.fixed_plants.is_empty() {
            c.randomization.draw(&c.params, &mut st.rng)
        } else {
            c.fixed_plants[self.index % c.fixed_plants.len()].clone()
        };
        // Construction validated every draw and fixed plant; an unchanged plant keeps its
        // discretisation.
        if model.params() != &params {
            *model = PlantModel::from_validated(params, c.control_period);
        }
        // A stepped, finite state carries its temperatures over (`carry_temperatures`); the
        // first reset starts from the parameters'.
        let carried = (c.carry_temperatures
            && state.t > 0.0
            && state.temp_surface.is_finite()
            && state.temp_body.is_finite())
        .then_some((state.temp_surface, state.temp_body));
        *state = model.initial_state();
        if let Some((surface, body)) = carried {
            (state.temp_surface, state.temp_body) = (surface, body);
        }
        st.metrics = MetricsAccumulator::new(c.lock, c.control_period);
        st.metrics.start(state.omega_e, accel_of(model, state));
        st.history.clear();
        st.episode_return = 0.0;
        st.running_cost = 0.0;
        st.length = 0;
        st.done = false;
        st.last = StepRow::default();
        st.sensors = c.sensors.measure(state, &mut st.rng, &mut st.history);
        if let Some(ctrl) = self.controller.as_mut() {
            ctrl.reset(&st.sensors);
        }
        write_obs(ctx, state, &st.sensors, &mut st.obs);
    }

    /// Starts one environment step, `action_repeat` control periods with the action held.
    /// The vector runs, per env, this, then [`Slot::control`], the plant's period and
    /// [`Slot::after_period`] for each period (until it returns `false`), then
    /// [`Slot::finish_step`]; in between it steps the plants of its envs together, in lanes.
    ///
    /// An env whose episode has ended is reset instead (next-step autoreset;
    /// `Disabled` never gets here, the vector refused the step): returns its new state, read
    /// from `state` (the plant's) only then, and the step runs no period. `None`: the step
    /// runs periods.
    pub fn begin_step(
        &mut self,
        ctx: &Context<'_>,
        model: &mut PlantModel,
        state: impl FnOnce() -> PlantState,
    ) -> Option<PlantState> {
        if self.state.done {
            let mut state = state();
            self.reset(ctx, model, &mut state);
            self.state.last.reset_in_step = true;
            return Some(state);
        }
        self.progress = Progress::default();
        None
    }

    /// The coil current \[A\] of the next control period and the engine request \[N m\] of a
    /// coordinated action: the action is held for `action_repeat` periods; the baseline of the
    /// residual mode runs every period. `state` reads the plant's state, called only where
    /// the full observation or the coordinated action needs it (a copy of every value).
    pub fn control(
        &mut self,
        ctx: &Context<'_>,
        model: &PlantModel,
        state: impl FnOnce() -> PlantState,
    ) -> (f64, Option<f64>) {
        let c = ctx.config;
        let st = &mut self.state;
        let full = c.observation == ObservationSet::Full;
        let coordinated = c.action_mode == ActionMode::Coordinated;
        let state = (full || coordinated).then(state);
        let base = match self.controller.as_mut() {
            Some(ctrl) => {
                let base = ctrl.current(&ControlInput {
                    sensors: &st.sensors,
                    state: state.as_ref().filter(|_| full),
                });
                st.last.base_current = Some(base);
                st.last.base_clamp_load = ctrl.desired_clamp_load();
                base
            }
            None => f64::NAN,
        };
        let current = ActionMap::new(c, &model.params().solenoid).current(st.action, base);
        self.progress.current = current;
        let request = state.filter(|_| coordinated).map(|state| {
            let pedal = ActionMap::pedal(st.engine_action);
            model.engine().demand_torque(pedal, state.omega_e)
        });
        (current, request)
    }

    /// After a control period: the metrics and the sensors, failure and success. Returns
    /// whether the step goes on to another period.
    pub fn after_period(
        &mut self,
        ctx: &Context<'_>,
        model: &PlantModel,
        state: &PlantState,
    ) -> bool {
        let c = ctx.config;
        let st = &mut self.state;
        let pr = &mut self.progress;
        pr.finite = state.is_finite();
        let sample = Sample {
            t: state.t,
            slip: state.omega_e - state.omega_c2,
            omega_e: state.omega_e,
            omega_w: state.omega_w,
            accel: accel_of(model, state),
            friction_energy: state.friction_loss,
            clamp_load: state.n_c,
            clamp_load_ref: self
                .controller
                .as_ref()
                .and_then(|k| k.desired_clamp_load()),
            above_limiter: state.omega_e > model.params().engine.limiter_cut_speed,
            current: pr.current,
        };
        let jerk = if pr.finite {
            st.metrics.push(&sample)
        } else {
            0.0
        };
        st.last.jerk = jerk;
        pr.failure = c.limits.failure(state, pr.finite);
        pr.success = pr.failure.is_none() && st.metrics.settled();
        if pr.finite {
            st.sensors = c.sensors.measure(state, &mut st.rng, &mut st.history);
        }
        !(pr.success || pr.failure.is_some() || state.t >= c.time_limit - 1e-9)
    }

    /// Ends a step that ran periods: reward, flags, observation, summary and autoreset.
    /// Returns whether it reset the plant (same-step autoreset): `state` changed only then.
    pub fn finish_step(
        &mut self,
        ctx: &Context<'_>,
        model: &mut PlantModel,
        state: &mut PlantState,
    ) -> bool {
        let c = ctx.config;
        let st = &mut self.state;
        let Progress {
            failure,
            success,
            finite,
            ..
        } = self.progress;
        st.length += 1;
        let terminated = success || failure.is_some();
        let truncated = !terminated && state.t >= c.time_limit - 1e-9;
        let ended = terminated || truncated;
        // What the step charges: the final metrics at the episode's end (its summary's), else
        // the so-far ones of the credit rule.
        let metrics = match c.credit {
            Credit::Running if !ended => st.metrics.running(),
            Credit::Known | Credit::Running => st.metrics.finish(),
        };
        let (reward, running_cost) = c.reward.step_reward(
            st.running_cost,
            &metrics,
            StepEnd {
                failure,
                unsuccessful_end: truncated,
            },
        );
        st.running_cost = running_cost;
        st.last.reward = reward;
        st.last.terminated = terminated;
        st.last.truncated = truncated;
        st.last.reset_in_step = false;
        st.episode_return += reward;
        if finite {
            write_obs(ctx, state, &st.sensors, &mut st.obs);
        } else {
            st.obs.iter_mut().for_each(|o| *o = 0.0);
        }
        st.last.summary = None;
        if ended {
            st.last.summary = Some(EpisodeSummary {
                metrics,
                cost: CostWeights::default().cost(&metrics, !success),
                success,
                failure,
                episode_return: st.episode_return,
                length: st.length,
            });
            st.final_obs.copy_from_slice(&st.obs);
            match c.autoreset {
                AutoReset::SameStep => {
                    // The outputs of this step outlive the reset: the accessors report "the
                    // last step", as in the other modes.
                    let outputs = st.last;
                    self.reset(ctx, model, state);
                    self.state.last = outputs;
                    return true;
                }
                AutoReset::NextStep | AutoReset::Disabled => st.done = true,
            }
        }
        false
    }
}

fn accel_of(model: &PlantModel, s: &PlantState) -> f64 {
    model.params().driveline.tyre_radius * s.wheel_accel
}

fn write_obs(ctx: &Context<'_>, s: &PlantState, sensors: &Sensors, out: &mut [f32]) {
    match ctx.config.observation {
        ObservationSet::Sensors => sensors::write_observation(sensors, ctx.signals, out),
        ObservationSet::Full => spec::write_full_observation(s, ctx.signals, ctx.full_index, out),
    }
}
