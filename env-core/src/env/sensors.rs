//! What a production AMT measures: the [`Sensors`] reading (the `sensors` observation and
//! what the baselines see), its imperfections ([`SensorModel`]: noise, quantisation, delay)
//! and its observation entries, declared once in the `sensors!` table.

use super::signal::Signal;
use crate::error::Validator;
use crate::plant::PlantState;
use crate::rng::EnvRng;
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Which noise and quantisation of [`SensorModel`] a measured signal gets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Channel {
    /// Simulated time: exact.
    Time,
    /// Bearing position.
    Position,
    /// Chamber pressure.
    Pressure,
    /// Shaft speeds.
    Speed,
    /// Coil current (noise, no quantisation).
    Current,
}

/// Declares [`Sensors`] and its observation table from one list: field, `PlantState` name,
/// observation unit, scale (SI per unit), bounds of the scaled entry, channel.
macro_rules! sensors {
    ($( #[doc = $doc:literal] $field:ident => $name:literal, $unit:literal, $scale:expr,
        [$low:expr, $high:expr], $channel:ident; )*) => {
        /// What a production AMT measures, in SI units (after the configured noise,
        /// quantisation and delay).
        #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
        pub struct Sensors {
            $( #[doc = $doc] pub $field: f64, )*
        }

        impl Sensors {
            /// Number of measured signals.
            pub const LEN: usize = [$($name),*].len();

            /// The entries of the `sensors` observation (`t`'s upper bound is a placeholder
            /// that [`observation_signals`] replaces with the time limit's).
            const TABLE: [(&'static str, &'static str, f64, f64, f64, Channel); Self::LEN] =
                [$( ($name, $unit, $scale, $low, $high, Channel::$channel) ),*];

            /// The values in table order.
            pub fn values(&self) -> [f64; Self::LEN] {
                [$( self.$field ),*]
            }

            /// From values in table order.
            pub fn from_values(v: [f64; Self::LEN]) -> Self {
                let [$( $field ),*] = v;
                Self { $( $field ),* }
            }

            /// The true values of the plant state (no imperfection).
            pub fn of_state(s: &PlantState) -> Self {
                let mut values = [0.0; PlantState::LEN];
                s.write(|k, v| values[k] = v);
                let pick = |name: &str| {
                    values[PlantState::index_of(name).expect("a sensor reads a state variable")]
                };
                Self { $( $field: pick($name) ),* }
            }
        }
    };
}

sensors! {
    /// Time since the episode started \[s\].
    t => "t", "s", 1.0, [0.0, 1.0], Time;
    /// Bearing position `x_c1` \[m\].
    x_c1 => "x_c1", "mm", 1e-3, [-1.0, 20.0], Position;
    /// Chamber (line-end) pressure `p_2` \[Pa\].
    p_2 => "p_2", "bar", 1e5, [-10.0, 100.0], Pressure;
    /// Engine speed `ω_e` \[rad/s\].
    omega_e => "omega_e", "100 rad/s", 100.0, [-20.0, 20.0], Speed;
    /// Gearbox input-shaft speed `ω_g` \[rad/s\].
    omega_g => "omega_g", "100 rad/s", 100.0, [-20.0, 20.0], Speed;
    /// Coil current `i_c` \[A\] applied over the last period.
    i_c => "i_c", "A", 1.0, [-1.0, 5.0], Current;
}

/// The entries of the `sensors` observation; `time_high` bounds the time entry.
pub fn observation_signals(time_high: f64) -> Vec<Signal> {
    Sensors::TABLE
        .iter()
        .map(|&(name, unit, scale, low, high, channel)| Signal {
            name: name.into(),
            unit: unit.into(),
            scale,
            low,
            high: if channel == Channel::Time {
                time_high
            } else {
                high
            },
        })
        .collect()
}

/// Sensor imperfections of the `sensors` observation (and of what the baseline sees).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct SensorModel {
    /// Standard deviation of white Gaussian noise on `x_c1` \[m\].
    pub position_noise: f64,
    /// Standard deviation on `p_2` \[Pa\].
    pub pressure_noise: f64,
    /// Standard deviation on `ω_e` and `ω_g` \[rad/s\].
    pub speed_noise: f64,
    /// Standard deviation on `i_c` \[A\].
    pub current_noise: f64,
    /// Quantisation step of `x_c1` \[m\] (0 = none).
    pub position_step: f64,
    /// Quantisation step of `p_2` \[Pa\].
    pub pressure_step: f64,
    /// Quantisation step of the speeds \[rad/s\].
    pub speed_step: f64,
    /// Delay of the measurements \[control periods\].
    pub delay: usize,
}

/// Largest sensor delay \[control periods\].
pub const MAX_DELAY: usize = 1000;

impl SensorModel {
    /// Records every bad field in `v` (the caller scopes it as `sensors`).
    pub(crate) fn check(&self, v: &mut Validator) {
        for (name, x) in [
            ("position_noise", self.position_noise),
            ("pressure_noise", self.pressure_noise),
            ("speed_noise", self.speed_noise),
            ("current_noise", self.current_noise),
            ("position_step", self.position_step),
            ("pressure_step", self.pressure_step),
            ("speed_step", self.speed_step),
        ] {
            v.non_negative(name, x);
        }
        if self.delay > MAX_DELAY {
            v.fail(
                "delay",
                self.delay,
                format!("must be at most {MAX_DELAY} periods"),
            );
        }
    }

    /// Noise standard deviation and quantisation step of a channel.
    fn imperfection(&self, channel: Channel) -> (f64, f64) {
        match channel {
            Channel::Time => (0.0, 0.0),
            Channel::Position => (self.position_noise, self.position_step),
            Channel::Pressure => (self.pressure_noise, self.pressure_step),
            Channel::Speed => (self.speed_noise, self.speed_step),
            Channel::Current => (self.current_noise, 0.0),
        }
    }

    /// Samples the sensors of `s` (noise, quantisation), pushes the reading into `history`
    /// and returns the delayed one (time is always the current time).
    pub(crate) fn measure(
        &self,
        s: &PlantState,
        rng: &mut EnvRng,
        history: &mut VecDeque<Sensors>,
    ) -> Sensors {
        let truth = Sensors::of_state(s).values();
        let mut read = [0.0; Sensors::LEN];
        // Draws in table order: the random stream is part of the reproducibility contract.
        for (k, (&v, row)) in truth.iter().zip(&Sensors::TABLE).enumerate() {
            let (std, step) = self.imperfection(row.5);
            let noisy = if std > 0.0 {
                v + std * standard_normal(rng)
            } else {
                v
            };
            read[k] = if step > 0.0 {
                (noisy / step).round() * step
            } else {
                noisy
            };
        }
        history.push_back(Sensors::from_values(read));
        while history.len() > self.delay + 1 {
            history.pop_front();
        }
        // Until `delay` periods have passed, the oldest reading (the initial one) is repeated.
        let mut delayed = *history.front().expect("just pushed");
        delayed.t = s.t;
        delayed
    }
}

/// Writes the scaled sensor observation into `out` (one entry per signal).
pub fn write_observation(s: &Sensors, signals: &[Signal], out: &mut [f32]) {
    for ((o, v), sg) in out.iter_mut().zip(s.values()).zip(signals) {
        *o = (v / sg.scale).clamp(sg.low, sg.high) as f32;
    }
}

/// Box-Muller: one standard normal draw.
fn standard_normal(rng: &mut EnvRng) -> f64 {
    let u1: f64 = 1.0 - rng.gen::<f64>();
    let u2: f64 = rng.gen::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::env_rng;

    #[test]
    fn table_and_fields_agree() {
        let s = Sensors {
            t: 1.0,
            x_c1: 2.0,
            p_2: 3.0,
            omega_e: 4.0,
            omega_g: 5.0,
            i_c: 6.0,
        };
        assert_eq!(Sensors::from_values(s.values()), s);
        let state = PlantState {
            x_c1: 2.0,
            omega_g: 5.0,
            ..Default::default()
        };
        let read = Sensors::of_state(&state);
        assert_eq!((read.x_c1, read.omega_g), (2.0, 5.0));
        let names: Vec<String> = observation_signals(4.0)
            .into_iter()
            .map(|s| s.name)
            .collect();
        assert_eq!(names, ["t", "x_c1", "p_2", "omega_e", "omega_g", "i_c"]);
    }

    #[test]
    fn delay_repeats_the_initial_reading_then_lags() {
        let model = SensorModel {
            delay: 2,
            ..Default::default()
        };
        let mut rng = env_rng(0, 0);
        let mut history = VecDeque::new();
        let mut s = PlantState::default();
        let mut seen = Vec::new();
        for k in 0..5 {
            s.t = k as f64;
            s.x_c1 = k as f64;
            seen.push(model.measure(&s, &mut rng, &mut history).x_c1);
        }
        assert_eq!(seen, [0.0, 0.0, 0.0, 1.0, 2.0]);
    }

    #[test]
    fn quantisation_rounds_to_the_step() {
        let model = SensorModel {
            pressure_step: 0.5,
            ..Default::default()
        };
        let s = PlantState {
            p_2: 1.3,
            ..Default::default()
        };
        let read = model.measure(&s, &mut env_rng(0, 0), &mut VecDeque::new());
        assert_eq!(read.p_2, 1.5);
    }
}
