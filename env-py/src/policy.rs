//! `Policy`: a native baseline controller per env, driven from observations, so that a
//! baseline can be evaluated like a learnt policy (`clutch_env.baselines`).

use crate::batch::matrix;
use crate::config;
use crate::error::{BindError, IntoPyResult};
use env_core::params::MAX_LINE_MODES;
use env_core::spec::{ObservationSet, Signal};
use env_core::{ActionMode, ControlInput, Controller, EnvConfig, Error, PlantState, Sensors};
use numpy::{PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Mutex;

/// Baseline controller `name` (`backstepping`, `ramp`, `pi`) as a policy for environments
/// configured by `config_json` (the options of `VecEnv`).
///
/// The environment must use `action_mode = "direct"`: the policy maps the controller's current
/// onto the normalised action. With `observation = "sensors"` the controller sees what the
/// environment measures (noise and delay included) and estimates the bearing velocity; with
/// `"full"` it also gets the true plant state (as the residual mode's baseline does).
/// Controllers are built on the nominal parameters, one per env, reset at episode starts.
#[pyclass(module = "clutch_env._native", name = "Policy")]
pub struct Policy {
    name: String,
    config: EnvConfig,
    signals: Vec<Signal>,
    controllers: Mutex<Vec<Box<dyn Controller>>>,
    last_t: Vec<f64>,
}

/// Index of each signal in [`PlantState`] storage order (line modes after the scalars).
fn state_index(sig: &Signal) -> Option<usize> {
    if let Some(k) = PlantState::index_of(&sig.name) {
        return Some(k);
    }
    let n = PlantState::NAMES.len();
    let mode = |prefix: &str| {
        sig.name
            .strip_prefix(prefix)
            .and_then(|i| i.parse::<usize>().ok())
            .filter(|&i| (1..=MAX_LINE_MODES).contains(&i))
    };
    mode("line_p")
        .map(|i| n + i - 1)
        .or_else(|| mode("line_q").map(|i| n + MAX_LINE_MODES + i - 1))
}

/// Sensors (and, for the full set, the state) back in SI units from one observation row.
fn decode(set: ObservationSet, signals: &[Signal], row: &[f32]) -> (Sensors, Option<PlantState>) {
    let mut values = [0.0; PlantState::LEN];
    for (sig, &v) in signals.iter().zip(row) {
        if let Some(k) = state_index(sig) {
            values[k] = f64::from(v) * sig.scale;
        }
    }
    let state = PlantState::read(|k| values[k]);
    let sensors = Sensors {
        t: state.t,
        x_c1: state.x_c1,
        p_2: state.p_2,
        omega_e: state.omega_e,
        omega_g: state.omega_g,
        i_c: state.i_c,
    };
    (sensors, (set == ObservationSet::Full).then_some(state))
}

impl Policy {
    fn build(&self, n: usize) -> Result<Vec<Box<dyn Controller>>, Error> {
        let factory = baselines::factory(&self.name)?;
        // The policy acts once per env step, which spans `action_repeat` control periods.
        let period = self.config.control_period * self.config.action_repeat as f64;
        (0..n)
            .map(|_| factory.build(&self.config.params, period))
            .collect()
    }
}

#[pymethods]
impl Policy {
    #[new]
    #[pyo3(signature = (name, config_json = "{}", params_path = None))]
    fn new(
        py: Python<'_>,
        name: &str,
        config_json: &str,
        params_path: Option<std::path::PathBuf>,
    ) -> PyResult<Self> {
        let config = config::parse(config_json, params_path.as_deref()).py_result(py)?;
        if config.action_mode != ActionMode::Direct {
            return Err(BindError::from(Error::input(
                "action_mode",
                "baseline policies give direct actions: use action_mode=\"direct\" \
                 (the residual mode has its baseline built in; its zero action is that baseline)",
            ))
            .into_py_err(py));
        }
        baselines::factory(name)
            .map_err(|e| BindError::about("name", e))
            .py_result(py)?;
        let signals = config.observation_signals();
        Ok(Self {
            name: name.into(),
            config,
            signals,
            controllers: Mutex::new(Vec::new()),
            last_t: Vec::new(),
        })
    }

    /// The controller's name.
    #[getter]
    fn name(&self) -> String {
        self.name.clone()
    }

    /// Actions `(n, 1)` float32 for observations `(n, obs_dim)` float32. A controller is reset
    /// where `episode_start` is true, on its first call, and (without `episode_start`) when
    /// the observed time goes back.
    #[pyo3(signature = (obs, episode_start = None))]
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        obs: PyReadonlyArray2<'py, f32>,
        episode_start: Option<PyReadonlyArray1<'py, bool>>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let (n, dim) = obs.as_array().dim();
        if dim != self.signals.len() {
            return Err(BindError::from(Error::input(
                "observation",
                format!(
                    "has {dim} entries per env, the `{:?}` set has {}",
                    self.config.observation,
                    self.signals.len()
                ),
            ))
            .into_py_err(py));
        }
        let rows: Vec<f32> = obs.as_array().iter().copied().collect();
        let starts: Option<Vec<bool>> =
            episode_start.map(|s| s.as_array().iter().copied().collect());
        if let Some(s) = &starts {
            if s.len() != n {
                return Err(BindError::from(Error::input(
                    "episode_start",
                    format!("has {} entries for {n} observations", s.len()),
                ))
                .into_py_err(py));
            }
        }
        let fresh = self.controllers.get_mut().map_or(0, |c| c.len()) != n;
        if fresh {
            let built = self.build(n).py_result(py)?;
            *self
                .controllers
                .get_mut()
                .map_err(|_| BindError::Poisoned.into_py_err(py))? = built;
            self.last_t = vec![f64::INFINITY; n];
        }
        let set = self.config.observation;
        let solenoid = &self.config.params.solenoid;
        let (lo, hi) = (solenoid.current_min, solenoid.current_max);
        let signals = &self.signals;
        let last_t = &mut self.last_t;
        let controllers = self
            .controllers
            .get_mut()
            .map_err(|_| BindError::Poisoned.into_py_err(py))?;
        let actions = py
            .detach(|| {
                catch_unwind(AssertUnwindSafe(|| {
                    let mut out = Vec::with_capacity(n);
                    for (i, ctrl) in controllers.iter_mut().enumerate() {
                        let (sensors, state) = decode(set, signals, &rows[i * dim..(i + 1) * dim]);
                        let start = match &starts {
                            Some(s) => s[i] || fresh,
                            None => fresh || sensors.t < last_t[i],
                        };
                        if start {
                            ctrl.reset(&sensors);
                        }
                        last_t[i] = sensors.t;
                        let i_c = ctrl.current(&ControlInput {
                            sensors: &sensors,
                            state: state.as_ref(),
                        });
                        // Inverse of the direct mode's map i = lo + (a + 1)/2·(hi − lo).
                        let a = 2.0 * (i_c - lo) / (hi - lo) - 1.0;
                        out.push(a.clamp(-1.0, 1.0) as f32);
                    }
                    out
                }))
            })
            .map_err(|p| BindError::panic(p).into_py_err(py))?;
        Ok(matrix(py, &actions, n, 1))
    }

    /// Forgets every controller's state (the next call resets them all).
    fn reset(&mut self) {
        if let Ok(c) = self.controllers.get_mut() {
            c.clear();
        }
        self.last_t.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decode_full_observation_roundtrips_state_names() {
        let signals = env_core::spec::observation_signals(ObservationSet::Full, 1.5, 6);
        let row: Vec<f32> = (0..signals.len()).map(|k| k as f32).collect();
        let (sensors, state) = decode(ObservationSet::Full, &signals, &row);
        let state = state.unwrap();
        let k = |name: &str| signals.iter().position(|s| s.name == name).unwrap();
        assert_eq!(sensors.x_c1, k("x_c1") as f64 * 1e-3);
        assert_eq!(state.v_c1, k("v_c1") as f64);
        assert_eq!(state.line.q[5], k("line_q6") as f64 * 1e-4);
    }

    #[test]
    fn decode_sensor_observation() {
        let signals = env_core::spec::observation_signals(ObservationSet::Sensors, 1.5, 6);
        let (s, state) = decode(
            ObservationSet::Sensors,
            &signals,
            &[0.5, 2.0, 10.0, 4.5, 2.0, 0.3],
        );
        assert!(state.is_none());
        assert_eq!((s.t, s.x_c1, s.p_2), (0.5, 2e-3, 1e6));
        assert_eq!((s.omega_e, s.omega_g), (450.0, 200.0));
        assert!((s.i_c - 0.3).abs() < 1e-6);
    }
}
