//! `VecEnv`: N engagement environments (env-core's [`VecEnv`]) behind one Python object.
//!
//! Every step is one call: the actions are copied in, the GIL is released while Rust steps
//! all envs, and observations, rewards and flags come back as fresh numpy arrays (one copy
//! from the Rust buffers). Panics are caught here; the object is then unusable.

use crate::config;
use crate::error::{BindError, BindResult, IntoPyResult};
use env_core::metrics::MetricKind;
use env_core::{ActionMode, EnvConfig, EpisodeSummary, Seeds, StepOutputs, VecEnv};
use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArrayDyn, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::Mutex;

/// N clutch-engagement environments stepped together in Rust (the engine of
/// `clutch_env.ClutchEnv`, `ClutchVectorEnv` and `sb3.ClutchVecEnv`).
///
/// `config_json` holds any subset of the options (the fields of `env_core::EnvConfig`);
/// `params_path` (a `.toml`/`.json` file) replaces its `params`. Env `i` draws from the random
/// stream keyed by `(seed, i)`.
#[pyclass(module = "clutch_env._native", name = "VecEnv")]
pub struct PyVecEnv {
    // `#[pyclass]` must be `Sync`; controllers are only `Send`. Methods take `&mut self`, so
    // the lock is never contended: `get_mut` only proves exclusivity.
    env: Mutex<VecEnv>,
    config_json: String,
    poisoned: bool,
}

fn mask_slice<'a>(mask: &'a Option<PyReadonlyArray1<'_, bool>>) -> BindResult<Option<&'a [bool]>> {
    mask.as_ref()
        .map(|m| {
            m.as_slice().map_err(|_| {
                BindError::from(env_core::Error::input(
                    "reset_mask",
                    "must be a contiguous array",
                ))
            })
        })
        .transpose()
}

impl PyVecEnv {
    /// Runs `f` on the env with the GIL released, catching panics.
    fn run<T: Send>(
        &mut self,
        py: Python<'_>,
        f: impl FnOnce(&mut VecEnv) -> env_core::Result<T> + Send,
    ) -> PyResult<T> {
        if self.poisoned {
            return Err(BindError::Poisoned.into_py_err(py));
        }
        let env = self
            .env
            .get_mut()
            .map_err(|_| BindError::Poisoned.into_py_err(py))?;
        let out = py.detach(|| catch_unwind(AssertUnwindSafe(|| f(env))));
        match out {
            Ok(r) => r.py_result(py),
            Err(payload) => {
                self.poisoned = true;
                Err(BindError::panic(payload).into_py_err(py))
            }
        }
    }

    fn env(&mut self, py: Python<'_>) -> PyResult<&mut VecEnv> {
        if self.poisoned {
            return Err(BindError::Poisoned.into_py_err(py));
        }
        self.env
            .get_mut()
            .map_err(|_| BindError::Poisoned.into_py_err(py))
    }

    fn config(&mut self, py: Python<'_>) -> PyResult<&EnvConfig> {
        Ok(self.env(py)?.config())
    }

    fn observations<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let env = self.env(py)?;
        Ok(matrix(
            py,
            env.observations(),
            env.num_envs(),
            env.obs_dim(),
        ))
    }
}

/// A fresh `rows × cols` array holding `data` (row-major).
pub fn matrix<'py, T: numpy::Element + Copy>(
    py: Python<'py>,
    data: &[T],
    rows: usize,
    cols: usize,
) -> Bound<'py, PyArray2<T>> {
    let array = PyArray2::<T>::zeros(py, [rows, cols], false);
    // SAFETY: the array was just created, is C-contiguous and no other reference to it exists.
    unsafe { array.as_slice_mut() }
        .expect("fresh array is contiguous")
        .copy_from_slice(data);
    array
}

/// One observation entry for Python: `(name, unit, scale, low, high)`.
pub type SignalRow = (String, String, f64, f64, f64);

/// The rows of `signals`.
pub fn signal_rows(signals: &[env_core::spec::Signal]) -> Vec<SignalRow> {
    signals
        .iter()
        .map(|s| (s.name.clone(), s.unit.clone(), s.scale, s.low, s.high))
        .collect()
}

/// What `step` returns: observations, rewards, terminated, truncated, info.
type StepOutput<'py> = (
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyAny>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyDict>,
);

fn opt(x: Option<f64>) -> f64 {
    x.unwrap_or(f64::NAN)
}

/// The summaries of the episodes that ended, as arrays over all envs (rows of the other envs
/// hold zeros or NaN).
fn summary_dict<'py>(py: Python<'py>, out: &StepOutputs<'_>) -> PyResult<Bound<'py, PyDict>> {
    let empty = EpisodeSummary {
        metrics: Default::default(),
        cost: Default::default(),
        success: false,
        failure: None,
        episode_return: f64::NAN,
        length: 0,
    };
    let rows: Vec<EpisodeSummary> = out.summaries.iter().map(|s| s.unwrap_or(empty)).collect();
    let d = PyDict::new(py);
    let f64s = |f: fn(&EpisodeSummary) -> f64| PyArray1::from_iter(py, rows.iter().map(f));
    let bools = |f: fn(&EpisodeSummary) -> bool| PyArray1::from_iter(py, rows.iter().map(f));
    d.set_item("success", bools(|s| s.success))?;
    d.set_item(
        "failure",
        PyArray1::from_iter(py, rows.iter().map(|s| s.failure.map_or(0u8, |f| f as u8))),
    )?;
    d.set_item("episode_return", f64s(|s| s.episode_return))?;
    d.set_item(
        "episode_length",
        PyArray1::from_iter(py, rows.iter().map(|s| s.length as i64)),
    )?;
    // The metrics and the engagement cost's terms, in the episode record's order
    // (`env_core::metrics::METRICS`, `COST_TERMS`); computed by the core, never recomputed.
    let numbers: Vec<_> = rows.iter().map(|s| s.metrics.numbers()).collect();
    for (k, metric) in env_core::metrics::METRICS.iter().enumerate() {
        if metric.kind == MetricKind::Flag {
            d.set_item(
                metric.name,
                PyArray1::from_iter(py, numbers.iter().map(|n| n[k] == Some(1.0))),
            )?;
        } else {
            d.set_item(
                metric.name,
                PyArray1::from_iter(py, numbers.iter().map(|n| opt(n[k]))),
            )?;
        }
    }
    d.set_item("cost", f64s(|s| s.cost.total))?;
    let terms: Vec<_> = rows.iter().map(|s| s.cost.terms()).collect();
    for (k, term) in env_core::metrics::COST_TERMS.iter().enumerate() {
        let column = PyArray1::from_iter(py, terms.iter().map(|t| t[k]));
        d.set_item(format!("cost_{}", term.name), column)?;
    }
    Ok(d)
}

#[pymethods]
impl PyVecEnv {
    #[new]
    #[pyo3(signature = (config_json, num_envs, seed = 0, params_path = None))]
    fn new(
        py: Python<'_>,
        config_json: &str,
        num_envs: usize,
        seed: u64,
        params_path: Option<PathBuf>,
    ) -> PyResult<Self> {
        let config = config::parse(config_json, params_path.as_deref()).py_result(py)?;
        let json = config::to_json(&config);
        // Building N plants discretises N fluid lines: release the GIL for it too.
        let env = py
            .detach(|| catch_unwind(|| baselines::make_env(config, num_envs, seed)))
            .map_err(|p| BindError::panic(p).into_py_err(py))?
            .py_result(py)?;
        Ok(Self {
            env: Mutex::new(env),
            config_json: json,
            poisoned: false,
        })
    }

    /// Number of envs.
    #[getter]
    fn num_envs(&mut self, py: Python<'_>) -> PyResult<usize> {
        Ok(self.env(py)?.num_envs())
    }

    /// Length of one observation.
    #[getter]
    fn obs_dim(&mut self, py: Python<'_>) -> PyResult<usize> {
        Ok(self.env(py)?.obs_dim())
    }

    /// The resolved configuration (every option, defaults included) as JSON.
    #[getter]
    fn config_json(&self) -> String {
        self.config_json.clone()
    }

    /// Autoreset mode: `next_step`, `same_step` or `disabled`.
    #[getter]
    fn autoreset(&mut self, py: Python<'_>) -> PyResult<String> {
        Ok(env_core::names::serde_name(&self.config(py)?.autoreset))
    }

    /// Whether the action is a residual over a baseline controller.
    #[getter]
    fn residual(&mut self, py: Python<'_>) -> PyResult<bool> {
        Ok(self.config(py)?.action_mode == ActionMode::Residual)
    }

    /// Control period \[s\].
    #[getter]
    fn control_period(&mut self, py: Python<'_>) -> PyResult<f64> {
        Ok(self.config(py)?.control_period)
    }

    /// The observation entries: `(name, unit, scale, low, high)`; entry = SI value / scale.
    fn signals(&mut self, py: Python<'_>) -> PyResult<Vec<SignalRow>> {
        Ok(signal_rows(self.env(py)?.signals()))
    }

    /// The action entries: `(name, unit, scale, low, high)`; `scale` is amperes per unit.
    fn action_signals(&mut self, py: Python<'_>) -> PyResult<Vec<SignalRow>> {
        Ok(signal_rows(self.env(py)?.action_signals()))
    }

    /// Resets the envs selected by `mask` (all if `None`); with `seed`, env `i` restarts its
    /// generator from `(seed, i)`. Returns every env's observation, `(num_envs, obs_dim)`.
    #[pyo3(signature = (seed = None, mask = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        mask: Option<PyReadonlyArray1<'py, bool>>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let mask: Option<Vec<bool>> = mask_slice(&mask).py_result(py)?.map(<[bool]>::to_vec);
        self.run(py, |env| env.reset(seed, mask.as_deref()).map(|_| ()))?;
        self.observations(py)
    }

    /// Like `reset`, with one seed per env: env `i` restarts from the stream
    /// `(seeds[i], stream_offset + i)`, or goes on with its own where `seeds[i]` is `None`.
    /// (`reset(seed)` is `reset_each([seed] * num_envs)`; a single env standing for env `k`
    /// of a vector uses `stream_offset = k`.)
    #[pyo3(signature = (seeds, mask = None, stream_offset = 0))]
    fn reset_each<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Vec<Option<u64>>,
        mask: Option<PyReadonlyArray1<'py, bool>>,
        stream_offset: u64,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let mask: Option<Vec<bool>> = mask_slice(&mask).py_result(py)?.map(<[bool]>::to_vec);
        self.run(py, |env| {
            env.reset_with(Seeds::Each(&seeds), mask.as_deref(), stream_offset)
                .map(|_| ())
        })?;
        self.observations(py)
    }

    /// Steps every env with its action in `[-1, 1]` (a float32 array of `num_envs ×
    /// action_dim` entries in any shape, read in C order; values outside are clipped, NaN is
    /// rejected and nothing changes).
    ///
    /// Returns `(obs, rewards, terminated, truncated, info)`. `info` holds:
    /// - `jerk` \[m/s³\];
    /// - `reset_in_step`: the envs autoreset at the start of this step instead of stepping
    ///   (`next_step` mode);
    /// - `complete`: the names of the per-step arrays that hold every row (no env was
    ///   autoreset, no entry is NaN);
    /// - in residual mode, `base_current` \[A\] and `clamp_load_ref` (the baseline's `n_cd`
    ///   \[N\], NaN where it has none);
    /// - when an episode ended, `final_obs` and `summary` (arrays over all envs, valid in the
    ///   rows of the envs that ended; `failure` codes 0 none, 1 stall, 2 over_pressure,
    ///   3 non_finite).
    ///
    /// Rewards are float64, or float32 with `float32_rewards` (what SB3 stores), converted in
    /// the one copy out of Rust.
    #[pyo3(signature = (actions, float32_rewards = false))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArrayDyn<'py, f32>,
        float32_rewards: bool,
    ) -> PyResult<StepOutput<'py>> {
        // Copied: another Python thread could write the array while the GIL is released. In C
        // order: `as_slice` also takes a Fortran-ordered array, in its memory order.
        let actions: Vec<f32> = match actions.as_slice() {
            Ok(s) if actions.is_c_contiguous() => s.to_vec(),
            _ => actions.as_array().iter().copied().collect(),
        };
        self.run(py, |env| env.step(&actions))?;
        let out = self.env(py)?.outputs();
        let (n, dim) = (out.num_envs, out.obs_dim);
        let obs = matrix(py, out.observations, n, dim);
        let rewards = if float32_rewards {
            PyArray1::from_iter(py, out.rewards.iter().map(|&r| r as f32)).into_any()
        } else {
            PyArray1::from_slice(py, out.rewards).into_any()
        };
        let info = PyDict::new(py);
        // The per-step columns (the baseline's in residual mode only), and which hold every row.
        let columns = [
            ("jerk", Some(out.jerk)),
            ("base_current", out.base_current),
            ("clamp_load_ref", out.clamp_load_ref),
        ];
        let mut complete = Vec::with_capacity(columns.len());
        for (name, column) in columns {
            if let Some(column) = column {
                info.set_item(name, PyArray1::from_slice(py, column))?;
                if out.holds_every_row(column) {
                    complete.push(name);
                }
            }
        }
        info.set_item("reset_in_step", PyArray1::from_slice(py, out.reset_in_step))?;
        info.set_item("complete", PyTuple::new(py, complete)?)?;
        if out.any_done() {
            info.set_item("final_obs", matrix(py, out.final_observations, n, dim))?;
            info.set_item("summary", summary_dict(py, &out)?)?;
        }
        let terminated = PyArray1::from_slice(py, out.terminated);
        let truncated = PyArray1::from_slice(py, out.truncated);
        Ok((obs, rewards, terminated, truncated, info))
    }

    /// The named plant signals (`PlantState` names, SI units) of every env, `(len(names),
    /// num_envs)`: the true state, for rendering and analysis.
    fn plant_columns<'py>(
        &mut self,
        py: Python<'py>,
        names: Vec<String>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let env = self.env(py)?;
        let n = env.num_envs();
        let mut data = Vec::with_capacity(names.len() * n);
        for name in &names {
            data.extend_from_slice(env.batch().column(name).py_result(py)?);
        }
        Ok(matrix(py, &data, names.len(), n))
    }

    /// The parameters of the plants of `envs` (every env by default) as JSON, one text each:
    /// the plant each env's episode drew (randomisation, `fixed_plants`), for a privileged
    /// critic and analysis. An episode keeps its plant, so this changes only at a reset.
    #[pyo3(signature = (envs = None))]
    fn params_json(&mut self, py: Python<'_>, envs: Option<Vec<i64>>) -> PyResult<Vec<String>> {
        let env = self.env(py)?;
        let n = env.num_envs();
        let envs = match envs {
            None => (0..n).collect(),
            Some(list) if list.len() > n => {
                return Err(env_core::Error::input(
                    "envs",
                    format!("{} indices: at most num_envs = {n}", list.len()),
                ))
                .py_result(py)
            }
            Some(list) => list
                .into_iter()
                .map(|i| {
                    usize::try_from(i).ok().filter(|&i| i < n).ok_or_else(|| {
                        env_core::Error::input("envs", format!("{i}: not an env index of 0..{n}"))
                    })
                })
                .collect::<env_core::Result<Vec<usize>>>()
                .py_result(py)?,
        };
        envs.into_iter()
            .map(|i| {
                serde_json::to_string(env.batch().model(i).params())
                    .map_err(|e| BindError::from(env_core::Error::input("params", e.to_string())))
                    .py_result(py)
            })
            .collect()
    }

    /// The complete state (plants, generators, episode state, controllers, last outputs) as
    /// JSON, to continue later with `restore_json` on an env of the same options and size.
    fn snapshot_json(&mut self, py: Python<'_>) -> PyResult<String> {
        self.run(py, |env| Ok(env.snapshot().to_json()))
    }

    /// Puts the env back to a `snapshot_json` state (checked first: on error nothing
    /// changes); returns the observations of every env.
    fn restore_json<'py>(
        &mut self,
        py: Python<'py>,
        snapshot: &str,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let text = snapshot.to_owned();
        self.run(py, move |env| {
            let snap = env_core::EnvSnapshot::from_json(&text)?;
            env.restore(&snap)
        })?;
        self.observations(py)
    }

    /// A list of `num_envs` new empty dicts: stable-baselines3's infos of a step in which no
    /// episode ended (fresh dicts, since wrappers may write into them), built in one native
    /// loop at about half the cost of Python's.
    fn empty_infos<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let n = self.env(py)?.num_envs();
        PyList::new(py, (0..n).map(|_| PyDict::new(py)))
    }

    /// Clamp-load reference of each env's baseline controller \[N\] (NaN without one).
    fn clamp_load_refs<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let env = self.env(py)?;
        Ok(PyArray1::from_iter(py, env.clamp_load_refs().map(opt)))
    }
}
