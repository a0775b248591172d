//! Open-loop runs: one plant under a coil-current profile, streamed or kept in memory.

use super::model::PlantModel;
use super::state::PlantState;
use crate::error::{Error, Result};
use crate::scenario::params::Params;
use crate::scenario::profile::CurrentProfile;

/// Most control periods of one open-loop run (10⁵ s at 1 ms): a longer `duration` is an
/// error before any work.
pub const MAX_OPEN_LOOP_PERIODS: u64 = 100_000_000;

/// The number of control periods of an open-loop run of `duration` \[s\]: finite, ≥ 0 and
/// at most [`MAX_OPEN_LOOP_PERIODS`] periods, else a named error.
pub fn open_loop_periods(control_period: f64, duration: f64) -> Result<u64> {
    if !(duration.is_finite() && duration >= 0.0) {
        return Err(Error::input(
            "duration",
            format!("{duration}: must be finite and >= 0"),
        ));
    }
    if !(control_period.is_finite() && control_period > 0.0) {
        return Err(Error::input(
            "control_period",
            format!("{control_period}: must be finite and > 0"),
        ));
    }
    let steps = (duration / control_period).round();
    if steps > MAX_OPEN_LOOP_PERIODS as f64 {
        return Err(Error::input(
            "duration",
            format!(
                "{duration} s is {steps:.0} control periods of {control_period} s, more than \
                 the {MAX_OPEN_LOOP_PERIODS} of one run"
            ),
        ));
    }
    Ok(steps as u64)
}

/// Runs one plant open loop for `duration` \[s\] with the current `current(t)` of each period
/// at its midpoint `t`, handing the initial state and then one state per period to `emit`
/// (constant memory). Bounds ([`open_loop_periods`]) checked before any work.
pub fn run_open_loop(
    params: Params,
    control_period: f64,
    duration: f64,
    mut current: impl FnMut(f64) -> Result<f64>,
    mut emit: impl FnMut(&PlantState) -> Result<()>,
) -> Result<()> {
    let steps = open_loop_periods(control_period, duration)?;
    let model = PlantModel::new(params, control_period)?;
    let mut s = model.initial_state();
    emit(&s)?;
    for k in 0..steps {
        model.step(&mut s, current((k as f64 + 0.5) * control_period)?);
        emit(&s)?;
    }
    Ok(())
}

/// Most control periods of an open-loop run whose states are kept in memory
/// ([`simulate_open_loop`]; 1000 s at 1 ms, ≈ 0.5 GB of states): longer runs stream
/// ([`run_open_loop`]).
pub const MAX_STORED_PERIODS: u64 = 1_000_000;

/// Runs one plant open loop under `profile` for `duration` \[s\]; the current of each period is
/// the profile at the period's midpoint. Returns the initial state and one state per period
/// ([`run_open_loop`] streams them instead). The bounds ([`open_loop_periods`], at most
/// [`MAX_STORED_PERIODS`]) are checked before anything is allocated.
pub fn simulate_open_loop(
    params: Params,
    profile: &CurrentProfile,
    control_period: f64,
    duration: f64,
) -> Result<Vec<PlantState>> {
    let steps = open_loop_periods(control_period, duration)?;
    if steps > MAX_STORED_PERIODS {
        return Err(Error::input(
            "duration",
            format!(
                "{duration} s is {steps} control periods of {control_period} s, more than the \
                 {MAX_STORED_PERIODS} whose states one run keeps in memory (stream longer runs: \
                 clutch-sim open-loop)"
            ),
        ));
    }
    let mut out = Vec::with_capacity(steps as usize + 1);
    run_open_loop(
        params,
        control_period,
        duration,
        |t| Ok(profile.eval(t)),
        |s| {
            out.push(*s);
            Ok(())
        },
    )?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stored_runs_are_bounded_before_any_work() {
        let p = CurrentProfile::builtin("fig6").unwrap();
        let run = |period: f64, duration: f64| {
            simulate_open_loop(Params::default(), &p, period, duration)
                .unwrap_err()
                .to_string()
        };
        for (period, duration, needle) in [
            (1e-3, 1e9, "more than the 1000000"),
            (1e-3, 1001.0, "more than the 1000000"),
            (1e-3, -1.0, "must be finite and >= 0"),
            (1e-3, f64::NAN, "must be finite and >= 0"),
            (0.0, 1.0, "control_period"),
            (f64::INFINITY, 1.0, "control_period"),
        ] {
            let e = run(period, duration);
            assert!(e.contains(needle), "{period} {duration}: {e}");
        }
        let states = simulate_open_loop(Params::default(), &p, 1e-3, 0.01).unwrap();
        assert_eq!(states.len(), 11);
    }

    #[test]
    fn run_lengths_are_bounded() {
        let e = open_loop_periods(1e-3, 1e20).unwrap_err().to_string();
        assert!(e.contains("duration") && e.contains("100000000"), "{e}");
        assert!(open_loop_periods(1e-3, -1.0).is_err());
    }
}
