//! Observation and action spaces: names, units, scales and bounds, the one source that every
//! front end builds its spaces from, and the decoding of an observation back to SI units.
//!
//! Observations are scaled to O(1) engineering units (mm, bar, kN, 100 rad/s, ...): each entry
//! is `value / scale`. Bounds are generous physical limits in those units, so that any
//! reachable state, noise included, lies inside (entries are clipped to them). The `sensors`
//! set is declared in [`crate::env::sensors`], the full set derives from
//! [`PlantState::VARIABLES`].

use super::sensors::{self, Sensors};
pub use super::signal::Signal;
use crate::parts::line::MAX_LINE_MODES;
use crate::plant::{Part, PlantState, LINE_MODE_UNITS};
use crate::scenario::params::Params;
use serde::{Deserialize, Serialize};

/// Which observation an environment returns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ObservationSet {
    /// What a production AMT measures: time, bearing position, chamber pressure, engine and
    /// input-shaft speeds, coil current (with the configured noise and delay).
    #[default]
    Sensors,
    /// The whole plant state, for privileged training (no noise, no delay).
    Full,
}

/// How the observation's entries are scaled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ObservationScale {
    /// Engineering units (s, mm, bar, 100 rad/s, A): entries up to tens (the pressure in bar).
    /// Default (the v0 and v1 ids).
    #[default]
    Engineering,
    /// Each entry over the largest magnitude of its bounds, so that every entry lies in
    /// \[−1, 1\] (a library without an observation normaliser trains on it). The `sensors`
    /// set only: the full state's entries have no physical bound to scale by.
    Bounds,
}

/// Bound for the entries of the full state that have no tighter physical limit.
const WIDE: f64 = 1e4;

/// Bounds of the coil current's entry \[A\] (both sets).
const CURRENT_BOUNDS: (f64, f64) = (-1.0, 5.0);

/// The entries of an observation set; `time_limit` \[s\] bounds the time entry, `modes` is the
/// number of line modes (full set only). The full set holds the core state variables only
/// (see [`observation_signals_for`]).
pub fn observation_signals(set: ObservationSet, time_limit: f64, modes: usize) -> Vec<Signal> {
    observation_signals_of(set, time_limit, modes, &[Part::Core])
}

/// The entries of an observation set for a plant with parameters `params`: the full set
/// holds, after the core variables and the line modes, the variables of every optional part
/// that `params` enables (the map engine's `T_e`, `T_req`, `T_air`, `fuel_cut`, `governor`
/// and the TCU's `tcu_lock_time`, `tcu_since_lock`, `tcu_ramp_from`).
pub fn observation_signals_for(
    set: ObservationSet,
    time_limit: f64,
    params: &Params,
) -> Vec<Signal> {
    let parts: Vec<Part> = [Part::Core, Part::Engine]
        .into_iter()
        .filter(|p| p.enabled(params))
        .collect();
    observation_signals_of(set, time_limit, params.line.modes, &parts)
}

fn observation_signals_of(
    set: ObservationSet,
    time_limit: f64,
    modes: usize,
    parts: &[Part],
) -> Vec<Signal> {
    let t_high = 2.0 * time_limit + 1.0;
    let scalars = |part: Part| {
        PlantState::VARIABLES
            .iter()
            .filter(move |var| var.part == part)
            .filter_map(move |var| {
                let (unit, scale) = var.observed?;
                let (low, high) = match var.name {
                    "t" => (0.0, t_high),
                    "i_c" => CURRENT_BOUNDS,
                    _ => (-WIDE, WIDE),
                };
                Some(Signal {
                    name: var.name.into(),
                    unit: unit.into(),
                    scale,
                    low,
                    high,
                })
            })
    };
    match set {
        ObservationSet::Sensors => sensors::observation_signals(t_high),
        ObservationSet::Full => {
            let mut v: Vec<Signal> = scalars(Part::Core).collect();
            for (prefix, _, unit, scale) in LINE_MODE_UNITS {
                v.extend((1..=modes).map(|i| Signal {
                    name: format!("{prefix}{i}"),
                    unit: unit.into(),
                    scale,
                    low: -WIDE,
                    high: WIDE,
                }));
            }
            for &part in parts.iter().filter(|&&p| p != Part::Core) {
                v.extend(scalars(part));
            }
            v
        }
    }
}

/// Storage index in [`PlantState`] of a full-set entry (line modes after the scalars).
pub fn state_index(name: &str) -> Option<usize> {
    if let Some(k) = PlantState::index_of(name) {
        return Some(k);
    }
    LINE_MODE_UNITS
        .iter()
        .enumerate()
        .find_map(|(part, (prefix, ..))| {
            let i: usize = name.strip_prefix(prefix)?.parse().ok()?;
            (1..=MAX_LINE_MODES)
                .contains(&i)
                .then(|| PlantState::NAMES.len() + part * MAX_LINE_MODES + i - 1)
        })
}

/// The storage indices of full-set entries (computed once per environment: the step writes
/// observations through them).
pub fn state_indices(signals: &[Signal]) -> Vec<usize> {
    signals
        .iter()
        .map(|sg| state_index(&sg.name).expect("full signal is a state variable"))
        .collect()
}

/// Writes the scaled full-state observation into `out`; `index` from [`state_indices`].
pub fn write_full_observation(
    s: &PlantState,
    signals: &[Signal],
    index: &[usize],
    out: &mut [f32],
) {
    let mut values = [0.0; PlantState::LEN];
    s.write(|k, v| values[k] = v);
    for ((o, sg), &k) in out.iter_mut().zip(signals).zip(index) {
        *o = (values[k] / sg.scale).clamp(sg.low, sg.high) as f32;
    }
}

/// An observation row back in SI units: the sensors and, for the full set, the state (the
/// inverse of the observation writers, up to clipping and `f32` rounding).
pub fn decode_observation(
    set: ObservationSet,
    signals: &[Signal],
    row: &[f32],
) -> (Sensors, Option<PlantState>) {
    match set {
        ObservationSet::Sensors => {
            let mut v = [0.0; Sensors::LEN];
            for ((x, sg), &o) in v.iter_mut().zip(signals).zip(row) {
                *x = f64::from(o) * sg.scale;
            }
            (Sensors::from_values(v), None)
        }
        ObservationSet::Full => {
            let mut values = [0.0; PlantState::LEN];
            for (sig, &o) in signals.iter().zip(row) {
                if let Some(k) = state_index(&sig.name) {
                    values[k] = f64::from(o) * sig.scale;
                }
            }
            let state = PlantState::read(|k| values[k]);
            (Sensors::of_state(&state), Some(state))
        }
    }
}

/// The action: one entry in `[-1, 1]` per env (two in `coordinated` mode; in residual mode
/// `[-action_bound, action_bound]`, [`EnvConfig::action_signals`](super::config::EnvConfig::action_signals)).
///
/// Direct mode maps it affinely onto the coil-current range; residual mode adds
/// `residual_scale × action` \[A\] to the baseline's current. Either is clipped to the range.
/// Coordinated mode: entry `i_c` as in direct mode, entry `pedal` the engine torque request
/// as a pedal position `(a + 1)/2`: `T_req = d·T_max(ω_e) − (1 − d)·T_f(ω_e)`, from closed
/// throttle (`a = −1`, the motoring drag) to full load (`a = 1`).
pub const ACTION_LOW: f32 = -1.0;
/// Upper bound of the action.
pub const ACTION_HIGH: f32 = 1.0;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_set_is_every_observed_state_variable_then_the_modes() {
        let signals = observation_signals(ObservationSet::Full, 1.5, 6);
        assert_eq!(signals.len(), 25 + 12);
        assert_eq!(signals[0].name, "t");
        assert_eq!(signals[22].name, "theta_gw");
        assert_eq!(signals[24].name, "temp_body");
        assert_eq!(signals[25].name, "line_p1");
        assert_eq!(signals[36].name, "line_q6");
        for s in &signals {
            assert!(state_index(&s.name).is_some(), "{}", s.name);
        }
        assert_eq!(state_index("line_p9"), None);
    }

    #[test]
    fn decode_full_observation_roundtrips_state_names() {
        let signals = observation_signals(ObservationSet::Full, 1.5, 6);
        let row: Vec<f32> = (0..signals.len()).map(|k| k as f32).collect();
        let (sensors, state) = decode_observation(ObservationSet::Full, &signals, &row);
        let state = state.unwrap();
        let k = |name: &str| signals.iter().position(|s| s.name == name).unwrap();
        assert_eq!(sensors.x_c1, k("x_c1") as f64 * 1e-3);
        assert_eq!(state.v_c1, k("v_c1") as f64);
        assert_eq!(state.line.q[5], k("line_q6") as f64 * 1e-4);
    }

    #[test]
    fn decode_inverts_the_writers() {
        let mut s = PlantState {
            t: 0.5,
            x_c1: 2e-3,
            p_2: 1e6,
            omega_e: 450.0,
            omega_g: 200.0,
            i_c: 0.25,
            ..Default::default()
        };
        s.line.p[1] = 3e5;
        let signals = observation_signals(ObservationSet::Full, 1.5, 6);
        let mut row = vec![0.0; signals.len()];
        write_full_observation(&s, &signals, &state_indices(&signals), &mut row);
        let (_, back) = decode_observation(ObservationSet::Full, &signals, &row);
        let back = back.unwrap();
        assert_eq!((back.x_c1 as f32, back.i_c), (2e-3, 0.25));
        assert_eq!(back.line.p[1], 3e5);
        let sensor_signals = observation_signals(ObservationSet::Sensors, 1.5, 6);
        let mut row = vec![0.0; 6];
        sensors::write_observation(&Sensors::of_state(&s), &sensor_signals, &mut row);
        let (read, none) = decode_observation(ObservationSet::Sensors, &sensor_signals, &row);
        assert!(none.is_none());
        assert_eq!((read.t, read.p_2, read.omega_e), (0.5, 1e6, 450.0));
    }
}
