//! Running baselines over sets of plants, and summarising their metrics.

use crate::make_env;
use env_core::metrics::METRICS;
use env_core::{ActionMode, AutoReset, EnvConfig, EpisodeSummary, Result};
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

/// Success rate and metric distributions of a set of episodes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// Episodes.
    pub episodes: usize,
    /// Fraction that ended in a held, settled lock-up without failure.
    pub success_rate: f64,
    /// Fraction that failed (stall, over-pressure, non-finite).
    pub failure_rate: f64,
    /// Named metric distributions (over the episodes that have the metric).
    pub metrics: Vec<(String, Option<Distribution>)>,
}

impl Report {
    /// Summarises `episodes`.
    pub fn of(episodes: &[EpisodeSummary]) -> Self {
        let n = episodes.len().max(1) as f64;
        // The engagement cost J of env-core (failures included, charged), then the reported
        // metrics of the episode record (`env_core::metrics::METRICS`) in its order.
        let cost: Vec<f64> = episodes.iter().map(|e| e.cost.total).collect();
        let mut metrics = vec![("engagement cost J [-]".to_string(), cost)];
        let numbers: Vec<_> = episodes.iter().map(|e| e.metrics.numbers()).collect();
        for (k, metric) in METRICS.iter().enumerate() {
            let Some((unit, scale)) = metric.report_unit() else {
                continue;
            };
            let label = if unit.is_empty() {
                metric.label.to_string()
            } else {
                format!("{} [{unit}]", metric.label)
            };
            let values = numbers.iter().filter_map(|n| n[k]).map(|x| x / scale);
            metrics.push((label, values.collect()));
        }
        Self {
            episodes: episodes.len(),
            success_rate: episodes.iter().filter(|e| e.success).count() as f64 / n,
            failure_rate: episodes.iter().filter(|e| e.failure.is_some()).count() as f64 / n,
            metrics: metrics
                .into_iter()
                .map(|(k, v)| (k, Distribution::of(&v)))
                .collect(),
        }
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
    for (k, (metric, _)) in reports[0].1.metrics.iter().enumerate() {
        s.push_str(&format!("\n| {metric} |"));
        for (_, r) in reports {
            s.push_str(&match &r.metrics[k].1 {
                Some(d) if d.count == 1 => format!(" {} |", fmt(d.mean)),
                Some(d) => format!(" {} / {} / {} |", fmt(d.mean), fmt(d.median), fmt(d.p95)),
                None => " – |".into(),
            });
        }
    }
    s.push('\n');
    s
}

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
}
