//! Coil-current profiles for open-loop runs, and the open-loop simulation itself.
//!
//! A profile is a list of `(t [s], i_c [A])` samples, interpolated linearly and held after
//! the last one. The built-in `fig6` profile resembles the sample current of the paper's
//! model validation (Fig. 6): closed at rest, a step to full current that opens the clutch,
//! a hold, a partial current that brings the bearing back towards the kiss point, and a ramp
//! to zero current that re-clamps the plate.

use crate::error::{Error, Result};
use crate::params::Params;
use crate::plant::{PlantModel, PlantState};

/// A piecewise-linear current profile.
#[derive(Debug, Clone, PartialEq)]
pub struct CurrentProfile {
    points: Vec<(f64, f64)>,
}

/// Names of the built-in profiles.
pub const BUILTIN_PROFILES: &[&str] = &["fig6"];

impl CurrentProfile {
    /// A profile from samples: times finite, strictly increasing, starting at ≥ 0; currents finite.
    pub fn new(points: Vec<(f64, f64)>) -> Result<Self> {
        if points.is_empty() {
            return Err(Error::input("profile", "needs at least one sample"));
        }
        for (k, &(t, i)) in points.iter().enumerate() {
            if !t.is_finite() || t < 0.0 {
                return Err(Error::input(
                    "profile",
                    format!("sample {k}: t = {t} must be finite and >= 0"),
                ));
            }
            if !i.is_finite() {
                return Err(Error::input(
                    "profile",
                    format!("sample {k}: i_c = {i} must be finite"),
                ));
            }
            if k > 0 && t <= points[k - 1].0 {
                return Err(Error::input(
                    "profile",
                    format!("sample {k}: t = {t} must exceed the previous time"),
                ));
            }
        }
        Ok(Self { points })
    }

    /// A built-in profile by name (see [`BUILTIN_PROFILES`]).
    pub fn builtin(name: &str) -> Result<Self> {
        match name {
            "fig6" => Self::new(vec![
                (0.0, 0.0),
                (0.05, 0.0),
                (0.06, 1.5),
                (0.40, 1.5),
                (0.42, 0.75),
                (0.70, 0.75),
                (1.00, 0.0),
                (1.40, 0.0),
            ]),
            other => Err(Error::input(
                "profile",
                format!(
                    "no built-in profile `{other}` (known: {})",
                    BUILTIN_PROFILES.join(", ")
                ),
            )),
        }
    }

    /// Parses CSV text with columns `t,i_c` (a header line is optional; `#` starts a comment).
    pub fn from_csv(text: &str) -> Result<Self> {
        let mut points = Vec::new();
        for (n, line) in text.lines().enumerate() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            if fields.len() != 2 {
                return Err(Error::input(
                    "profile",
                    format!(
                        "line {}: expected 2 columns `t,i_c`, got {}",
                        n + 1,
                        fields.len()
                    ),
                ));
            }
            match (fields[0].parse::<f64>(), fields[1].parse::<f64>()) {
                (Ok(t), Ok(i)) => points.push((t, i)),
                _ if points.is_empty() && fields[0] == "t" => continue,
                _ => {
                    return Err(Error::input(
                        "profile",
                        format!("line {}: `{line}` is not two numbers", n + 1),
                    ))
                }
            }
        }
        Self::new(points)
    }

    /// Current at time `t` \[A\].
    pub fn eval(&self, t: f64) -> f64 {
        let p = &self.points;
        if t <= p[0].0 {
            return p[0].1;
        }
        let k = p.partition_point(|&(ti, _)| ti <= t);
        if k >= p.len() {
            return p[p.len() - 1].1;
        }
        let ((t0, i0), (t1, i1)) = (p[k - 1], p[k]);
        i0 + (i1 - i0) * (t - t0) / (t1 - t0)
    }

    /// Time of the last sample \[s\].
    pub fn duration(&self) -> f64 {
        self.points[self.points.len() - 1].0
    }
}

/// Runs one plant open loop under `profile` for `duration` \[s\]; the current of each period is
/// the profile at the period's midpoint. Returns the initial state and one state per period.
pub fn simulate_open_loop(
    params: Params,
    profile: &CurrentProfile,
    control_period: f64,
    duration: f64,
) -> Result<Vec<PlantState>> {
    if !(duration.is_finite() && duration >= 0.0) {
        return Err(Error::input(
            "duration",
            format!("{duration}: must be finite and >= 0"),
        ));
    }
    let model = PlantModel::new(params, control_period)?;
    let mut s = model.initial_state();
    let steps = (duration / control_period).round() as usize;
    let mut out = Vec::with_capacity(steps + 1);
    out.push(s);
    for k in 0..steps {
        model.step(&mut s, profile.eval((k as f64 + 0.5) * control_period));
        out.push(s);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_and_interpolation() {
        let p = CurrentProfile::from_csv("t,i_c\n0,0\n1,1 # ramp\n\n2,1\n").unwrap();
        assert_eq!(p.eval(0.5), 0.5);
        assert_eq!(p.eval(5.0), 1.0);
        assert!(CurrentProfile::from_csv("0,0\n0,1\n").is_err());
        assert!(CurrentProfile::from_csv("0,x\n").is_err());
    }
}
