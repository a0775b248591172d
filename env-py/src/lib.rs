//! Native core of the `clutch_env` Python package (`clutch_env._native`).
//!
//! Fronts only convert: every physics, reward and episode rule lives in env-core, every
//! baseline in `baselines`. This crate turns options (JSON built by the Python layer) into an
//! [`env_core::EnvConfig`], numpy arrays into slices and back, and core errors into the
//! exception tree of [`error`]. The GIL is released whenever Rust simulates.
#![warn(missing_docs)]

pub mod batch;
pub mod config;
pub mod error;
pub mod policy;
pub mod remote;
pub mod report;

use error::{BindError, IntoPyResult};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::time::Instant;

/// Runs `f` without the GIL, turning a panic into `InternalError`.
fn detached<T: Send>(
    py: Python<'_>,
    f: impl FnOnce() -> env_core::Result<T> + Send,
) -> PyResult<T> {
    py.detach(|| catch_unwind(AssertUnwindSafe(f)))
        .map_err(|p| BindError::panic(p).into_py_err(py))?
        .py_result(py)
}

/// Open-loop run of one plant under a coil-current profile.
///
/// `profile` is a list of `(t [s], i_c [A])` samples (interpolated linearly, held after the
/// last); `profile_name` picks a built-in profile instead (`fig6`), `profile_csv` parses CSV
/// text with columns `t,i_c` (header optional, `#` comments). `params_json`/`params_path`
/// give the parameters (any subset of fields, or a `.toml`/`.json` file); `initial` is the
/// actuator's start (`closed`, `open`, `kiss_point`). `duration` defaults to the profile's
/// last sample time. Returns a dict of float64 arrays, one entry per control period plus the
/// initial state, named as `PlantState` (docs/MODEL.md symbols, SI units) plus `line_p{i}`,
/// `line_q{i}` for the line modes.
#[pyfunction]
#[pyo3(signature = (profile = None, profile_name = None, profile_csv = None, params_json = None, params_path = None, initial = None, control_period = 1e-3, duration = None))]
#[allow(clippy::too_many_arguments)]
fn simulate<'py>(
    py: Python<'py>,
    profile: Option<Vec<(f64, f64)>>,
    profile_name: Option<&str>,
    profile_csv: Option<&str>,
    params_json: Option<&str>,
    params_path: Option<PathBuf>,
    initial: Option<&str>,
    control_period: f64,
    duration: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    use env_core::profile::{simulate_open_loop, CurrentProfile};
    use env_core::{Error, PlantState};
    let mut params = config::parse_params(params_json, params_path.as_deref()).py_result(py)?;
    if let Some(name) = initial {
        params.scenario.initial_actuator =
            env_core::names::parse_name("initial", name).py_result(py)?;
    }
    let profile = match (profile, profile_name, profile_csv) {
        (Some(points), None, None) => CurrentProfile::new(points),
        (None, Some(name), None) => CurrentProfile::builtin(name),
        (None, None, Some(text)) => CurrentProfile::from_csv(text),
        (None, None, None) => CurrentProfile::builtin("fig6"),
        _ => Err(Error::input(
            "profile",
            "give one of samples, a built-in name or CSV text",
        )),
    }
    .py_result(py)?;
    // env-core bounds the run (duration, period, stored states) before allocating.
    let duration = duration.unwrap_or(profile.duration());
    let modes = params.line.modes;
    let states = detached(py, || {
        simulate_open_loop(params, &profile, control_period, duration)
    })?;
    let out = PyDict::new(py);
    let scalars = PlantState::NAMES.len();
    let mut columns = vec![Vec::with_capacity(states.len()); scalars];
    for s in &states {
        // Storage order puts the scalars first, in `NAMES` order.
        s.write(|k, v| {
            if k < scalars {
                columns[k].push(v)
            }
        });
    }
    for (name, column) in PlantState::NAMES.iter().zip(columns) {
        out.set_item(*name, PyArray1::from_vec(py, column))?;
    }
    for i in 0..modes {
        out.set_item(
            format!("line_p{}", i + 1),
            PyArray1::from_iter(py, states.iter().map(|s| s.line.p[i])),
        )?;
        out.set_item(
            format!("line_q{}", i + 1),
            PyArray1::from_iter(py, states.iter().map(|s| s.line.q[i])),
        )?;
    }
    Ok(out)
}

/// Native stepping speed, without Python in the loop: builds `num_envs` envs of
/// `config_json`, resets them, then times `steps` calls of `VecEnv::step` with all actions
/// equal to `action` (autoreset as configured). Returns the elapsed seconds of the stepping.
#[pyfunction]
#[pyo3(signature = (config_json, num_envs, steps, action = 0.0, seed = 0))]
fn bench_native(
    py: Python<'_>,
    config_json: &str,
    num_envs: usize,
    steps: usize,
    action: f32,
    seed: u64,
) -> PyResult<f64> {
    let config = config::parse(config_json, None).py_result(py)?;
    detached(py, || {
        let mut env = baselines::make_env(config, num_envs, seed)?;
        let actions = vec![action; num_envs];
        let start = Instant::now();
        for _ in 0..steps {
            env.step(std::hint::black_box(&actions))?;
        }
        Ok(start.elapsed().as_secs_f64())
    })
}

/// Every option with its default, as JSON (the fields of `env_core::EnvConfig`).
#[pyfunction]
fn default_config_json() -> String {
    config::to_json(&env_core::EnvConfig::default())
}

/// The documented nominal randomisation ranges, as JSON (`env_core::Randomization::nominal`).
#[pyfunction]
fn nominal_randomization_json() -> String {
    serde_json::to_string(&env_core::Randomization::nominal()).expect("serialises")
}

/// The documented randomisation ranges of a task (`engagement`, `upshift`, `downshift`,
/// `launch`), as JSON (`env_core::Randomization::for_task`).
#[pyfunction]
fn task_randomization_json(py: Python<'_>, task: &str) -> PyResult<String> {
    let task = env_core::names::parse_name("task", task).py_result(py)?;
    Ok(serde_json::to_string(&env_core::Randomization::for_task(task)).expect("serialises"))
}

/// The settings a baseline runs with on a task when it is given none (the paper's), as JSON
/// (`baselines::default_settings`).
#[pyfunction]
fn baseline_settings_json(py: Python<'_>, name: &str, task: &str) -> PyResult<String> {
    let task = env_core::names::parse_name("task", task).py_result(py)?;
    let settings = baselines::default_settings(name, task).py_result(py)?;
    Ok(settings.to_string())
}

/// The observation entries of an observation set (`sensors` or `full`):
/// `(name, unit, scale, low, high)`.
#[pyfunction]
#[pyo3(signature = (observation = "sensors", time_limit = 1.5, modes = 6))]
fn observation_signals(
    py: Python<'_>,
    observation: &str,
    time_limit: f64,
    modes: usize,
) -> PyResult<Vec<batch::SignalRow>> {
    let set = env_core::names::parse_name("observation", observation).py_result(py)?;
    Ok(batch::signal_rows(&env_core::spec::observation_signals(
        set, time_limit, modes,
    )))
}

/// Native core of `clutch_env`: the batched environment (`VecEnv`), baseline controllers as
/// policies (`Policy`), the open-loop simulator (`simulate`), a stepping benchmark and the
/// exception tree. Use it through the `clutch_env` package.
#[pymodule]
mod _native {
    #[pymodule_export]
    use super::batch::PyVecEnv;
    #[pymodule_export]
    use super::policy::Policy;
    #[pymodule_export]
    use super::remote::{remote_codes, remote_default_endpoint, PyRemoteShards};
    #[pymodule_export]
    use super::report::{distribution, report_table, PyReport};
    #[pymodule_export]
    use super::{
        baseline_settings_json, bench_native, default_config_json, nominal_randomization_json,
        observation_signals, simulate, task_randomization_json,
    };
    use pyo3::prelude::*;

    #[pymodule_init]
    fn init(m: &Bound<'_, PyModule>) -> PyResult<()> {
        crate::error::register(m)?;
        crate::report::register(m)?;
        m.add("BASELINES", baselines::BASELINES.to_vec())?;
        // The vehicle tasks (`env_core::params::Task::preset`): every one gets Gymnasium ids.
        let tasks = env_core::params::Task::ALL
            .into_iter()
            .filter(|t| t.is_vehicle());
        m.add("VEHICLE_TASKS", tasks.map(|t| t.name()).collect::<Vec<_>>())?;
        // Failure codes of the summaries' `failure` arrays: index = code, 0 = none.
        let failures = env_core::Failure::ALL.iter().map(|f| f.name());
        let names: Vec<String> = std::iter::once("none".to_string())
            .chain(failures)
            .collect();
        m.add("FAILURE_NAMES", names)?;
        // The episode record (`env_core::metrics`): the summary columns and the docs text.
        let metrics: Vec<_> = env_core::metrics::METRICS
            .iter()
            .map(|x| (x.name, x.unit, x.label, x.kind.name()))
            .collect();
        m.add("METRICS", metrics)?;
        let terms: Vec<_> = env_core::metrics::COST_TERMS
            .iter()
            .map(|t| (t.name, t.unit, t.scale, t.weight, t.formula, t.label))
            .collect();
        m.add("COST_TERMS", terms)?;
        m.add("__version__", env!("CARGO_PKG_VERSION"))?;
        Ok(())
    }
}
