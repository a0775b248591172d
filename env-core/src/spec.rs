//! Observation and action spaces: names, units, scales and bounds, the one source that every
//! front end builds its spaces from.
//!
//! Observations are scaled to O(1) engineering units (mm, bar, kN, 100 rad/s, ...): each entry
//! is `value / scale`. Bounds are generous physical limits in those units, so that any
//! reachable state, noise included, lies inside (entries are clipped to them).

use crate::controller::Sensors;
use crate::params::MAX_LINE_MODES;
use crate::plant::PlantState;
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

/// One observation entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Signal {
    /// Name (MODEL.md symbol).
    pub name: String,
    /// Unit of the scaled entry.
    pub unit: String,
    /// SI value per unit of the entry.
    pub scale: f64,
    /// Lower bound of the entry.
    pub low: f64,
    /// Upper bound of the entry.
    pub high: f64,
}

fn sig(name: &str, unit: &str, scale: f64, low: f64, high: f64) -> Signal {
    Signal {
        name: name.into(),
        unit: unit.into(),
        scale,
        low,
        high,
    }
}

/// Bound for the entries of the full state that have no tighter physical limit.
const WIDE: f64 = 1e4;

/// The entries of an observation set; `time_limit` [s] bounds the time entry, `modes` is the
/// number of line modes (full set only).
pub fn observation_signals(set: ObservationSet, time_limit: f64, modes: usize) -> Vec<Signal> {
    let t_high = 2.0 * time_limit + 1.0;
    match set {
        ObservationSet::Sensors => vec![
            sig("t", "s", 1.0, 0.0, t_high),
            sig("x_c1", "mm", 1e-3, -1.0, 20.0),
            sig("p_2", "bar", 1e5, -10.0, 100.0),
            sig("omega_e", "100 rad/s", 100.0, -20.0, 20.0),
            sig("omega_g", "100 rad/s", 100.0, -20.0, 20.0),
            sig("i_c", "A", 1.0, -1.0, 5.0),
        ],
        ObservationSet::Full => {
            let mut v = vec![
                sig("t", "s", 1.0, 0.0, t_high),
                sig("i_c", "A", 1.0, -1.0, 5.0),
                sig("f_m", "10 N", 10.0, -WIDE, WIDE),
                sig("x_v", "mm", 1e-3, -WIDE, WIDE),
                sig("v_v", "m/s", 1.0, -WIDE, WIDE),
                sig("q_1", "1e-4 m³/s", 1e-4, -WIDE, WIDE),
                sig("p_1", "bar", 1e5, -WIDE, WIDE),
                sig("q_2", "1e-4 m³/s", 1e-4, -WIDE, WIDE),
                sig("p_2", "bar", 1e5, -WIDE, WIDE),
                sig("x_c1", "mm", 1e-3, -WIDE, WIDE),
                sig("v_c1", "m/s", 1.0, -WIDE, WIDE),
                sig("f_b", "kN", 1e3, -WIDE, WIDE),
                sig("x_c2", "mm", 1e-3, -WIDE, WIDE),
                sig("v_c2", "m/s", 1.0, -WIDE, WIDE),
                sig("n_c", "kN", 1e3, -WIDE, WIDE),
                sig("mu", "-", 1.0, -WIDE, WIDE),
                sig("T_c", "100 N m", 100.0, -WIDE, WIDE),
                sig("omega_e", "100 rad/s", 100.0, -WIDE, WIDE),
                sig("omega_c2", "100 rad/s", 100.0, -WIDE, WIDE),
                sig("omega_g", "100 rad/s", 100.0, -WIDE, WIDE),
                sig("omega_w", "100 rad/s", 100.0, -WIDE, WIDE),
                sig("theta_cg", "0.1 rad", 0.1, -WIDE, WIDE),
                sig("theta_gw", "0.1 rad", 0.1, -WIDE, WIDE),
            ];
            for i in 0..modes {
                v.push(sig(&format!("line_p{}", i + 1), "bar", 1e5, -WIDE, WIDE));
            }
            for i in 0..modes {
                v.push(sig(
                    &format!("line_q{}", i + 1),
                    "1e-4 m³/s",
                    1e-4,
                    -WIDE,
                    WIDE,
                ));
            }
            v
        }
    }
}

/// Writes the scaled sensor observation into `out` (length 6).
pub fn write_sensor_observation(s: &Sensors, signals: &[Signal], out: &mut [f32]) {
    let raw = [s.t, s.x_c1, s.p_2, s.omega_e, s.omega_g, s.i_c];
    for ((o, v), sg) in out.iter_mut().zip(raw).zip(signals) {
        *o = (v / sg.scale).clamp(sg.low, sg.high) as f32;
    }
}

/// Writes the scaled full-state observation into `out`.
pub fn write_full_observation(s: &PlantState, signals: &[Signal], modes: usize, out: &mut [f32]) {
    let n_scalar = signals.len() - 2 * modes;
    let mut values = [0.0; PlantState::LEN];
    s.write(|k, v| values[k] = v);
    for (k, sg) in signals.iter().enumerate() {
        let v = if k < n_scalar {
            values[PlantState::index_of(&sg.name).expect("full signal is a state variable")]
        } else if k < n_scalar + modes {
            s.line.p[k - n_scalar]
        } else {
            s.line.q[k - n_scalar - modes]
        };
        out[k] = (v / sg.scale).clamp(sg.low, sg.high) as f32;
    }
    debug_assert!(modes <= MAX_LINE_MODES);
}

/// The action: one entry in `[-1, 1]` per env.
///
/// Direct mode maps it affinely onto the coil-current range; residual mode adds
/// `residual_scale × action` [A] to the baseline's current. Either is clipped to the range.
pub const ACTION_LOW: f32 = -1.0;
/// Upper bound of the action.
pub const ACTION_HIGH: f32 = 1.0;
