//! Every option of the environment ([`EnvConfig`]) and its validation, run once per
//! construction.

use super::reward::{Credit, FailureLimits, RewardWeights};
use super::sensors::SensorModel;
use super::spec::{self, ObservationScale, ObservationSet, Signal, ACTION_HIGH, ACTION_LOW};
use crate::error::{Error, Result, Validator};
use crate::metrics::LockCriteria;
use crate::scenario::params::Params;
use crate::scenario::randomization::Randomization;
use crate::scenario::task::Task;
use serde::{Deserialize, Serialize};

/// How the action becomes a coil current.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ActionMode {
    /// The action is the (normalised) current.
    #[default]
    Direct,
    /// The action is added to the baseline controller's current.
    Residual,
    /// Two entries per env: the (normalised) current as in `direct`, and the engine torque
    /// request as a pedal position `(a + 1)/2` between closed throttle (`−T_f`) and full load
    /// (`T_max`), replacing the TCU's request (clutch-throttle co-ordination). Needs the map
    /// engine (`params.engine.model = "map"`).
    Coordinated,
}

impl ActionMode {
    /// Action entries per env.
    pub fn dim(self) -> usize {
        match self {
            ActionMode::Direct | ActionMode::Residual => 1,
            ActionMode::Coordinated => 2,
        }
    }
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

/// Largest residual action bound (`action_bound`): a float32 action keeps seven significant
/// digits over the whole range.
pub const MAX_ACTION_BOUND: f64 = 1000.0;

/// Largest number of stepping threads (each is an OS thread of the env's own pool).
pub const MAX_THREADS: usize = 256;

/// Largest number of fixed plants (each is validated and kept in memory).
pub const MAX_FIXED_PLANTS: usize = 100_000;

/// Most entries of any list in a JSON configuration (e.g. `randomization.gears`,
/// `fixed_plants`, a table's points): longer ones are refused before they are deserialised
/// (their validation would take seconds).
pub const MAX_CONFIG_LIST: usize = 4096;

/// Refuses the first list in the JSON options `v` longer than [`MAX_CONFIG_LIST`], naming its
/// path from `root` (e.g. `config.randomization.gears`; `""` for none) and its length.
pub fn check_list_lengths(v: &serde_json::Value, root: &str) -> Result<()> {
    fn long_list(v: &serde_json::Value, path: &str) -> Option<(String, usize)> {
        let join = |k: &str| match path {
            "" => k.to_string(),
            _ => format!("{path}.{k}"),
        };
        match v {
            serde_json::Value::Array(a) if a.len() > MAX_CONFIG_LIST => {
                Some((path.into(), a.len()))
            }
            serde_json::Value::Array(a) => a
                .iter()
                .enumerate()
                .find_map(|(i, x)| long_list(x, &format!("{path}[{i}]"))),
            serde_json::Value::Object(o) => o.iter().find_map(|(k, x)| long_list(x, &join(k))),
            _ => None,
        }
    }
    match long_list(v, root) {
        Some((path, len)) => Err(Error::input(
            path,
            format!("has {len} entries, more than the {MAX_CONFIG_LIST} allowed"),
        )),
        None => Ok(()),
    }
}

/// Every option of the environment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvConfig {
    /// The scenario this configuration runs (must equal `params.scenario.task`). Default
    /// `engagement`, the paper's. [`EnvConfig::for_task`] gives each task's preset, and
    /// [`EnvConfig::from_json`] starts from the preset of the `task` it names, so that
    /// `{"task": "launch"}` alone is the complete launch task.
    pub task: Task,
    /// Nominal plant and scenario (the baseline controllers are built on these).
    pub params: Params,
    /// Per-episode randomisation around `params` (none by default).
    pub randomization: Randomization,
    /// Control period \[s\]. Default 1e-3.
    pub control_period: f64,
    /// Episode time limit \[s\]. Default 1.5.
    pub time_limit: f64,
    /// Observation set. Default `sensors`.
    pub observation: ObservationSet,
    /// Scaling of the observation's entries. Default `engineering`.
    pub observation_scale: ObservationScale,
    /// Sensor noise, quantisation, delay.
    pub sensors: SensorModel,
    /// Action mode. Default `direct`.
    pub action_mode: ActionMode,
    /// Residual scale \[A per unit action\]. Default 0.375 (a quarter of the current range).
    pub residual_scale: f64,
    /// Bound of the residual action: actions lie in `[-action_bound, action_bound]` and are
    /// clipped there, so the residual's authority is `action_bound × residual_scale` \[A\].
    /// A small scale with a wide bound keeps a fresh policy's unit noise small in current
    /// without letting its mean hide that noise behind the box's clip. Default 1 (the only
    /// value of the direct and coordinated modes, whose actions span the current range).
    pub action_bound: f64,
    /// Baseline controller of the residual mode. Default `backstepping`.
    pub residual_controller: String,
    /// Settings of the residual baseline: a JSON object of any subset of the fields of its
    /// settings struct (the `baselines` crate validates it into that struct, naming a bad
    /// field `residual_settings.<name>`), or `null` for its defaults. Default `null`.
    pub residual_settings: serde_json::Value,
    /// Reward weights.
    pub reward: RewardWeights,
    /// When the reward charges the terms known only at the end of a window. Default `known`.
    pub credit: Credit,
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
    /// Carry the lining's temperatures (`temp_surface`, `temp_body`) from the end of an env's
    /// episode into its next one instead of starting at `params.thermal.initial_temperature`
    /// (repeated launches heat the clutch; docs/MODEL.md §6.5). Default false.
    pub carry_temperatures: bool,
}

impl Default for EnvConfig {
    fn default() -> Self {
        Self {
            task: Task::Engagement,
            params: Params::default(),
            randomization: Randomization::default(),
            control_period: 1e-3,
            time_limit: 1.5,
            observation: ObservationSet::Sensors,
            observation_scale: ObservationScale::Engineering,
            sensors: SensorModel::default(),
            action_mode: ActionMode::Direct,
            residual_scale: 0.375,
            action_bound: 1.0,
            residual_controller: "backstepping".into(),
            residual_settings: serde_json::Value::Null,
            reward: RewardWeights::default(),
            credit: Credit::Known,
            lock: LockCriteria::default(),
            limits: FailureLimits::default(),
            autoreset: AutoReset::NextStep,
            threads: 0,
            action_repeat: 1,
            fixed_plants: Vec::new(),
            carry_temperatures: false,
        }
    }
}

impl EnvConfig {
    /// The options of `task` ([`Task::preset`]): [`Params::for_task`], the task's time limit,
    /// and for a vehicle task the engine's stall speed (`engine.stall_speed`, 50 rad/s) as the
    /// idle limit (the default's is 80 rad/s). No randomisation, like the default:
    /// `Randomization::for_task` gives the documented ranges of each task.
    pub fn for_task(task: Task) -> Self {
        let params = Params::for_task(task);
        let mut c = Self {
            task,
            time_limit: task.preset().time_limit,
            ..Self::default()
        };
        if task.is_vehicle() {
            c.limits.idle_speed = params.engine.stall_speed;
        }
        c.params = params;
        c
    }

    /// Checks every option (parameters and randomisation included). Parameter errors are
    /// named by their path from the config (`params.valve.spool_mass`, `fixed_plants[3]....`).
    pub fn validate(&self) -> Result<()> {
        self.params.validate().map_err(|e| e.within("params"))?;
        if self.params.scenario.task != self.task {
            return Err(Error::input(
                "task",
                format!(
                    "{}: params.scenario.task is {} (build the config with EnvConfig::for_task, \
                     or name the task in the JSON)",
                    crate::names::serde_name(&self.task),
                    crate::names::serde_name(&self.params.scenario.task)
                ),
            ));
        }
        self.randomization.validate_against(&self.params)?;
        if self.fixed_plants.len() > MAX_FIXED_PLANTS {
            return Err(Error::input(
                "fixed_plants",
                format!(
                    "has {} entries: at most {MAX_FIXED_PLANTS}",
                    self.fixed_plants.len()
                ),
            ));
        }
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
        v.scope("sensors", |v| self.sensors.check(v));
        if self.observation_scale == ObservationScale::Bounds
            && self.observation != ObservationSet::Sensors
        {
            v.fail(
                "observation_scale",
                "bounds",
                "scales the sensors set only (observation = \"sensors\")",
            );
        }
        v.non_negative("residual_scale", self.residual_scale);
        if self.action_mode == ActionMode::Residual {
            v.within("action_bound", self.action_bound, 1e-3, MAX_ACTION_BOUND);
        } else if self.action_bound != 1.0 {
            v.fail(
                "action_bound",
                self.action_bound,
                "must be 1 outside the residual mode (the action spans the current range)",
            );
        }
        if !(self.residual_settings.is_null() || self.residual_settings.is_object()) {
            v.fail(
                "residual_settings",
                &self.residual_settings,
                "must be an object of the baseline's settings, or null",
            );
        }
        if self.action_mode == ActionMode::Coordinated
            && self.params.engine.model != crate::parts::engine::EngineModel::Map
        {
            v.fail(
                "action_mode",
                "coordinated",
                "needs the map engine (params.engine.model = \"map\", or a task other than engagement)",
            );
        }
        if let Some(k) = self
            .fixed_plants
            .iter()
            .position(|p| p.engine.model != self.params.engine.model)
        {
            v.fail(
                &format!("fixed_plants[{k}].engine.model"),
                crate::names::serde_name(&self.fixed_plants[k].engine.model),
                "must equal params.engine.model (the observation depends on it)",
            );
        }
        if self.threads > MAX_THREADS {
            v.fail(
                "threads",
                self.threads,
                format!("must be at most {MAX_THREADS} (0 = one per core)"),
            );
        }
        v.scope("reward", |v| self.reward.check(v));
        v.scope("lock", |v| {
            v.positive("slip_threshold", self.lock.slip_threshold);
            v.non_negative("hold_time", self.lock.hold_time);
            v.non_negative("settle_time", self.lock.settle_time);
        });
        v.scope("limits", |v| self.limits.check(v));
        v.finish()
    }

    /// Parses a JSON config without validating it (the environment validates once, when it is
    /// built): missing fields keep the values of the preset of the `task` it names (the
    /// defaults without one), see [`with_task_preset`].
    pub fn from_json(text: &str) -> Result<Self> {
        let parse = |e: serde_json::Error| Error::Parse {
            what: "environment config".into(),
            message: e.to_string(),
        };
        let value: serde_json::Value = serde_json::from_str(text).map_err(parse)?;
        serde_json::from_value(with_task_preset(value)?).map_err(parse)
    }

    /// The observation entries of this configuration.
    pub fn observation_signals(&self) -> Vec<Signal> {
        let signals =
            spec::observation_signals_for(self.observation, self.time_limit, &self.params);
        match self.observation_scale {
            ObservationScale::Engineering => signals,
            ObservationScale::Bounds => signals.into_iter().map(Signal::over_bounds).collect(),
        }
    }

    /// The action entries of this configuration (`scale`: amperes per unit action).
    pub fn action_signals(&self) -> Vec<Signal> {
        let s = &self.params.solenoid;
        let signal = |name: &str, scale: f64| Signal {
            name: name.into(),
            unit: "normalised".into(),
            scale,
            low: f64::from(ACTION_LOW),
            high: f64::from(ACTION_HIGH),
        };
        let residual = Signal {
            low: -self.action_bound,
            high: self.action_bound,
            ..signal("delta_i_c", self.residual_scale)
        };
        let current = 0.5 * (s.current_max - s.current_min);
        match self.action_mode {
            ActionMode::Direct => vec![signal("i_c", current)],
            ActionMode::Residual => vec![residual],
            // The request's scale is its pedal span: half a pedal per unit action.
            ActionMode::Coordinated => vec![signal("i_c", current), signal("pedal", 0.5)],
        }
    }
}

/// The JSON options `options` laid over the preset of the task they name
/// ([`EnvConfig::for_task`]; an object without `task` is returned unchanged, and its missing
/// fields then take [`EnvConfig::default`]'s values): objects are merged field by field, any
/// other value replaces the preset's. The fronts parse their options through this, so that
/// every one of them gets the same task presets and the same list bound
/// ([`check_list_lengths`], checked first).
pub fn with_task_preset(options: serde_json::Value) -> Result<serde_json::Value> {
    check_list_lengths(&options, "")?;
    let Some(task) = options.get("task") else {
        return Ok(options);
    };
    let task: Task = serde_json::from_value(task.clone())
        .map_err(|e| Error::input("task", format!("{task}: {e}")))?;
    let mut base = serde_json::to_value(EnvConfig::for_task(task)).expect("config serialises");
    merge(&mut base, options);
    Ok(base)
}

fn merge(base: &mut serde_json::Value, over: serde_json::Value) {
    match (base, over) {
        (serde_json::Value::Object(b), serde_json::Value::Object(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_lists_are_refused_before_deserialising_naming_the_list() {
        let gears = vec![2; MAX_CONFIG_LIST + 1];
        let text = serde_json::json!({"task": "upshift", "randomization": {"gears": gears}});
        let e = EnvConfig::from_json(&text.to_string())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`randomization.gears`") && e.contains("4097 entries"),
            "{e}"
        );
        let x = vec![0.0; MAX_CONFIG_LIST + 1];
        let text = serde_json::json!({"fixed_plants": [{}, {"plate": {"cushion": {"x": x}}}]});
        let e = EnvConfig::from_json(&text.to_string())
            .unwrap_err()
            .to_string();
        assert!(e.contains("`fixed_plants[1].plate.cushion.x`"), "{e}");
        let ok = serde_json::json!({"randomization": {"gears": vec![2; MAX_CONFIG_LIST]}});
        assert!(check_list_lengths(&ok, "config").is_ok());
    }

    #[test]
    fn randomised_gears_are_bounded_and_repeats_validated_once() {
        let mut c = EnvConfig::default();
        c.randomization.gears = Some(vec![2; crate::scenario::randomization::MAX_GEARS + 1]);
        let e = c.validate().unwrap_err().to_string();
        assert!(
            e.contains("randomization.gears") && e.contains("at most 64"),
            "{e}"
        );
        c.randomization.gears = Some(vec![2; crate::scenario::randomization::MAX_GEARS]);
        c.validate().unwrap();
    }

    #[test]
    fn the_action_bound_is_the_residual_modes_and_sets_its_box() {
        let mut c = EnvConfig {
            action_mode: ActionMode::Residual,
            residual_scale: 0.005,
            action_bound: 10.0,
            ..Default::default()
        };
        c.validate().unwrap();
        let a = &c.action_signals()[0];
        assert_eq!((a.low, a.high, a.scale), (-10.0, 10.0, 0.005));
        for bad in [0.0, -1.0, f64::NAN, MAX_ACTION_BOUND * 2.0] {
            c.action_bound = bad;
            let e = c.validate().unwrap_err().to_string();
            assert!(e.contains("action_bound"), "{e}");
        }
        c.action_mode = ActionMode::Direct;
        c.action_bound = 10.0;
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("action_bound") && e.contains("residual"), "{e}");
    }
}
