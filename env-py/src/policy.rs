//! `Policy`: a native baseline controller per env, driven from observations, so that a
//! baseline can be evaluated like a learnt policy (`clutch_env.baselines`).

use crate::batch::matrix;
use crate::config;
use crate::error::{BindError, IntoPyResult};
use env_core::spec::{self, Signal};
use env_core::{ActionMap, ActionMode, ControlInput, Controller, EnvConfig, Error};
use numpy::{PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Mutex;

/// Baseline controller `name` (`backstepping`, `ramp`, `pi`, `slip_control`) as a policy for
/// environments configured by `config_json` (the options of `VecEnv`), with `settings_json`
/// (a JSON object of any subset of the controller's settings, or none for its defaults).
///
/// The environment must use `action_mode = "direct"`: the policy maps the controller's current
/// onto the normalised action. With `observation = "sensors"` the controller sees what the
/// environment measures (noise and delay included) and estimates the bearing velocity; with
/// `"full"` it also gets the true plant state (as the residual mode's baseline does).
/// Controllers are built on the nominal parameters, one per env, reset at episode starts.
#[pyclass(module = "clutch_env._native", name = "Policy")]
pub struct Policy {
    name: String,
    /// The controller's settings (a JSON object over its defaults, or null).
    settings: serde_json::Value,
    config: EnvConfig,
    signals: Vec<Signal>,
    controllers: Mutex<Vec<Box<dyn Controller>>>,
    last_t: Vec<f64>,
}

impl Policy {
    fn build(&self, n: usize) -> Result<Vec<Box<dyn Controller>>, Error> {
        let factory = baselines::factory_with(&self.name, &self.settings, "settings")?;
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
    #[pyo3(signature = (name, config_json = "{}", params_path = None, settings_json = None))]
    fn new(
        py: Python<'_>,
        name: &str,
        config_json: &str,
        params_path: Option<std::path::PathBuf>,
        settings_json: Option<&str>,
    ) -> PyResult<Self> {
        let config = config::parse(config_json, params_path.as_deref()).py_result(py)?;
        config.validate().py_result(py)?;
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
        let settings: serde_json::Value = match settings_json {
            None => serde_json::Value::Null,
            Some(text) => serde_json::from_str(text)
                .map_err(|e| Error::input("settings", format!("not JSON: {e}")))
                .py_result(py)?,
        };
        // Validated now (named errors `settings.<name>`), used at the first `act`.
        baselines::factory_with(name, &settings, "settings").py_result(py)?;
        let signals = config.observation_signals();
        Ok(Self {
            name: name.into(),
            settings,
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
        let map = ActionMap::new(&self.config, &self.config.params.solenoid);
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
                        let row = &rows[i * dim..(i + 1) * dim];
                        let (sensors, state) = spec::decode_observation(set, signals, row);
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
                        out.push(map.action(i_c, f64::NAN) as f32);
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
