//! The evaluation report for Python's `evaluate`: the rows, statistics and table of
//! `baselines::evaluation`, so that `evaluate` and `clutch-sim compare` report through one
//! implementation.

use crate::error::IntoPyResult;
use baselines::evaluation::{self, Distribution, Report};
use env_core::Error;
use pyo3::prelude::*;

/// `(count, mean, median, p95)` of a distribution.
pub type DistributionTuple = (usize, f64, f64, f64);

fn tuple(d: &Distribution) -> DistributionTuple {
    (d.count, d.mean, d.median, d.p95)
}

/// `(count, mean, median, p95)` of `values`, `None` if empty: the statistics of every report
/// (`baselines::evaluation::Distribution`: the 95th percentile is the nearest rank, an
/// observed value).
#[pyfunction]
pub fn distribution(values: Vec<f64>) -> Option<DistributionTuple> {
    Distribution::of(&values).as_ref().map(tuple)
}

/// The report of a set of episodes (`baselines::evaluation::Report`): `success` and `failed`
/// hold one flag per episode, `values` one list per row of `REPORT_ROWS` with each episode's
/// value in the row's unit (NaN: the episode has none).
#[pyclass(module = "clutch_env._native", name = "Report", frozen)]
pub struct PyReport(Report);

#[pymethods]
impl PyReport {
    #[new]
    fn new(
        py: Python<'_>,
        success: Vec<bool>,
        failed: Vec<bool>,
        values: Vec<Vec<f64>>,
    ) -> PyResult<Self> {
        if failed.len() != success.len() {
            let reason = format!("{} flags for {} episodes", failed.len(), success.len());
            return Err(Error::input("failed", reason)).py_result(py);
        }
        let count = |flags: &[bool]| flags.iter().filter(|&&f| f).count();
        let report = Report::of_values(success.len(), count(&success), count(&failed), &values);
        report.py_result(py).map(Self)
    }

    /// Number of episodes.
    #[getter]
    fn episodes(&self) -> usize {
        self.0.episodes
    }

    /// Fraction of the episodes that succeeded.
    #[getter]
    fn success_rate(&self) -> f64 {
        self.0.success_rate
    }

    /// Fraction of the episodes that failed.
    #[getter]
    fn failure_rate(&self) -> f64 {
        self.0.failure_rate
    }

    /// `(label, (count, mean, median, p95) or None)` of every row, in `REPORT_ROWS` order.
    #[getter]
    fn metrics(&self) -> Vec<(String, Option<DistributionTuple>)> {
        let rows = self.0.metrics.iter();
        rows.map(|(label, d)| (label.clone(), d.as_ref().map(tuple)))
            .collect()
    }
}

/// The Markdown table of `reports` (`(name, report)`) side by side, as `clutch-sim compare`
/// prints it: success and failure rates, then `mean / median / p95` per row.
#[pyfunction]
pub fn report_table(reports: Vec<(String, PyRef<'_, PyReport>)>) -> String {
    let reports: Vec<_> = reports
        .iter()
        .map(|(name, r)| (name.as_str(), r.0.clone()))
        .collect();
    evaluation::markdown_table(&reports)
}

/// Adds `REPORT_ROWS`: `(key, label, summary column, scale)` of every row of the report, in
/// its order (the value in the row's unit is the summary column's divided by the scale).
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let rows = evaluation::rows().into_iter();
    m.add(
        "REPORT_ROWS",
        rows.map(|r| (r.key, r.label, r.column, r.scale))
            .collect::<Vec<_>>(),
    )
}
