//! Running baselines over sets of plants, and the report of a set of episodes: its rows
//! ([`rows`], from the episode record), their statistics ([`Distribution`], [`Report`]) and
//! its table ([`markdown_table`]). `clutch-sim compare` and Python's `evaluate` (through
//! `clutch_env._native`) both report with these.

use crate::make_env;
use env_core::metrics::{Shown, METRICS};
use env_core::{ActionMode, AutoReset, EnvConfig, EpisodeSummary, Error, Result};
use serde::Serialize;

/// Runs one episode in each of `num_envs` envs of `config` with `controller` alone (residual
/// mode with zero action), seeded by `seed`; returns the summaries in env order.
pub fn run_baseline(
    mut config: EnvConfig,
    controller: &str,
    num_envs: usize,
    seed: u64,
) -> Result<Vec<EpisodeSummary>> {
    config.action_mode = ActionMode::Residual;
    config.residual_controller = controller.into();
    config.autoreset = AutoReset::NextStep;
    let mut env = make_env(config, num_envs, seed)?;
    let mut out: Vec<Option<EpisodeSummary>> = vec![None; num_envs];
    let zeros = vec![0.0f32; num_envs];
    while out.iter().any(Option::is_none) {
        env.step(&zeros)?;
        for (slot, s) in out.iter_mut().zip(env.summaries()) {
            if slot.is_none() {
                *slot = s.copied();
            }
        }
    }
    Ok(out
        .into_iter()
        .map(|s| s.expect("every env finished"))
        .collect())
}

/// Mean, median and 95th percentile of a sample: the one definition of these statistics for
/// every report (`clutch-sim compare`, Python `evaluate` through `clutch_env._native.distribution`).
///
/// The mean sums the sorted values; the median of an even count is the mean of the middle two;
/// the 95th percentile is the **nearest rank**: the value of rank `⌈0.95·n⌉` (1-based) of the
/// sorted sample, so always an observed episode's value (not NumPy's default linear
/// interpolation between two of them).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Distribution {
    /// Number of values.
    pub count: usize,
    /// Mean.
    pub mean: f64,
    /// Median.
    pub median: f64,
    /// 95th percentile (nearest rank).
    pub p95: f64,
}

impl Distribution {
    /// The distribution of `values` (`None` if empty).
    pub fn of(values: &[f64]) -> Option<Self> {
        if values.is_empty() {
            return None;
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let rank = |q: f64| v[((q * n as f64).ceil() as usize).clamp(1, n) - 1];
        let median = if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        };
        Some(Self {
            count: n,
            mean: v.iter().sum::<f64>() / n as f64,
            median,
            p95: rank(0.95),
        })
    }
}

/// A row of the report: the engagement cost `J`, then every metric of the episode record that
/// the record shows (its `shown` column, `env_core::metrics::METRICS`), in its report unit.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The value's name in the report unit: the metric's, with `_<unit>` appended when the
    /// report divides it out of its SI unit (`dissipated_energy_kj`); `cost` for `J`.
    pub key: String,
    /// The row's label with its unit (`dissipated energy [kJ]`).
    pub label: String,
    /// The summary column it reads (`cost` or the metric's name, in SI units).
    pub column: &'static str,
    /// The divisor from the SI value to the report unit.
    pub scale: f64,
    /// The metric's index in `METRICS` (`None`: the cost).
    metric: Option<usize>,
}

impl Row {
    /// The value of episode `e` in the report unit (`None`: the episode has none).
    pub fn value(&self, e: &EpisodeSummary) -> Option<f64> {
        match self.metric {
            None => Some(e.cost.total),
            Some(k) => e.metrics.numbers()[k].map(|x| x / self.scale),
        }
    }
}

/// The rows of every report, in their order.
pub fn rows() -> Vec<Row> {
    let cost = Row {
        key: "cost".into(),
        label: "engagement cost J [-]".into(),
        column: "cost",
        scale: 1.0,
        metric: None,
    };
    let metrics = METRICS.iter().enumerate().filter_map(|(k, m)| {
        let (unit, scale) = m.report_unit()?;
        Some(Row {
            key: if m.shown == Shown::Si {
                m.name.to_string()
            } else {
                format!("{}_{}", m.name, unit.to_lowercase())
            },
            label: if unit.is_empty() {
                m.label.to_string()
            } else {
                format!("{} [{unit}]", m.label)
            },
            column: m.name,
            scale,
            metric: Some(k),
        })
    });
    std::iter::once(cost).chain(metrics).collect()
}

/// Success rate, failure rate and the distribution of every row's values ([`rows`]) over a
/// set of episodes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// Episodes.
    pub episodes: usize,
    /// Fraction that ended in a held, settled lock-up without failure.
    pub success_rate: f64,
    /// Fraction that failed (stall, over-pressure, non-finite).
    pub failure_rate: f64,
    /// Each row's label and distribution, in [`rows`] order (over the episodes with a finite
    /// value; `None`: none has one).
    pub metrics: Vec<(String, Option<Distribution>)>,
}

impl Report {
    /// Summarises `episodes`.
    pub fn of(episodes: &[EpisodeSummary]) -> Self {
        let values: Vec<Vec<f64>> = rows()
            .iter()
            .map(|r| episodes.iter().filter_map(|e| r.value(e)).collect())
            .collect();
        let successes = episodes.iter().filter(|e| e.success).count();
        let failures = episodes.iter().filter(|e| e.failure.is_some()).count();
        Self::of_values(episodes.len(), successes, failures, &values)
            .expect("one value list per row, counts within the episodes")
    }

    /// The report of `episodes` episodes, `successes` of them successful and `failures`
    /// failed, with `values[k]` the values of row `k` of [`rows`] in its report unit (a
    /// non-finite value counts as none). An error names the argument that does not fit.
    pub fn of_values(
        episodes: usize,
        successes: usize,
        failures: usize,
        values: &[Vec<f64>],
    ) -> Result<Self> {
        let rows = rows();
        if values.len() != rows.len() {
            let reason = format!(
                "{} lists: one per report row ({})",
                values.len(),
                rows.len()
            );
            return Err(Error::input("values", reason));
        }
        for (field, count) in [("successes", successes), ("failures", failures)] {
            if count > episodes {
                let reason = format!("{count}: more than the {episodes} episodes");
                return Err(Error::input(field, reason));
            }
        }
        let rate = |count: usize| count as f64 / episodes.max(1) as f64;
        let finite = |v: &[f64]| {
            v.iter()
                .copied()
                .filter(|x| x.is_finite())
                .collect::<Vec<_>>()
        };
        Ok(Self {
            episodes,
            success_rate: rate(successes),
            failure_rate: rate(failures),
            metrics: rows
                .into_iter()
                .zip(values)
                .map(|(r, v)| (r.label, Distribution::of(&finite(v))))
                .collect(),
        })
    }
}

/// A Markdown table of reports side by side: one row per metric, `mean / median / p95` cells.
pub fn markdown_table(reports: &[(&str, Report)]) -> String {
    let mut s = String::from("| metric |");
    for (name, _) in reports {
        s.push_str(&format!(" {name} |"));
    }
    s.push_str("\n|---|");
    s.push_str(&"---|".repeat(reports.len()));
    s.push_str("\n| success rate |");
    for (_, r) in reports {
        s.push_str(&format!(
            " {:.1} % ({} episodes) |",
            100.0 * r.success_rate,
            r.episodes
        ));
    }
    s.push_str("\n| failure rate |");
    for (_, r) in reports {
        s.push_str(&format!(" {:.1} % |", 100.0 * r.failure_rate));
    }
    let Some((_, first)) = reports.first() else {
        return s + "\n";
    };
    for (k, (metric, _)) in first.metrics.iter().enumerate() {
        s.push_str(&format!("\n| {metric} |"));
        for (_, r) in reports {
            s.push_str(&format!(" {} |", cell(r.metrics[k].1.as_ref())));
        }
    }
    s.push('\n');
    s
}

/// A report cell: `mean / median / p95`, the value alone for a single one, `–` for none.
pub fn cell(d: Option<&Distribution>) -> String {
    match d {
        Some(d) if d.count == 1 => fmt(d.mean),
        Some(d) => format!("{} / {} / {}", fmt(d.mean), fmt(d.median), fmt(d.p95)),
        None => "–".into(),
    }
}

/// Three significant figures or so: no decimals from 100, two from 1, three below.
fn fmt(x: f64) -> String {
    if x.abs() >= 100.0 {
        format!("{x:.0}")
    } else if x.abs() >= 1.0 {
        format!("{x:.2}")
    } else {
        format!("{x:.3}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distribution_by_hand() {
        let d = Distribution::of(&[4.0, 1.0, 3.0, 2.0]).unwrap();
        assert_eq!((d.mean, d.median, d.p95), (2.5, 2.5, 4.0));
        assert!(Distribution::of(&[]).is_none());
    }

    #[test]
    fn rows_follow_the_episode_record() {
        let rows = rows();
        assert_eq!((rows[0].key.as_str(), rows[0].column), ("cost", "cost"));
        let energy = rows
            .iter()
            .find(|r| r.column == "dissipated_energy")
            .unwrap();
        assert_eq!(
            (energy.key.as_str(), energy.label.as_str(), energy.scale),
            ("dissipated_energy_kj", "dissipated energy [kJ]", 1e3)
        );
        // Every shown metric, once, in the record's order; the hidden ones not.
        let shown: Vec<_> = METRICS
            .iter()
            .filter(|m| m.report_unit().is_some())
            .map(|m| m.name)
            .collect();
        assert_eq!(
            rows[1..].iter().map(|r| r.column).collect::<Vec<_>>(),
            shown
        );
        assert!(rows.iter().all(|r| r.column != "locked"));
    }

    #[test]
    fn values_leave_out_non_finite_ones_and_bad_counts_are_named() {
        let mut values = vec![vec![]; rows().len()];
        values[0] = vec![3.0, f64::NAN, 1.0];
        let r = Report::of_values(3, 2, 1, &values).unwrap();
        assert_eq!((r.success_rate, r.failure_rate), (2.0 / 3.0, 1.0 / 3.0));
        assert_eq!(r.metrics[0].1.unwrap().count, 2);
        assert!(r.metrics[1].1.is_none());
        assert_eq!(cell(r.metrics[0].1.as_ref()), "2.00 / 2.00 / 3.00");
        assert_eq!(cell(None), "–");
        let e = Report::of_values(3, 4, 0, &values).unwrap_err().to_string();
        assert!(e.contains("successes") && e.contains("4"), "{e}");
        let e = Report::of_values(3, 0, 0, &values[1..])
            .unwrap_err()
            .to_string();
        assert!(e.contains("values"), "{e}");
    }
}
