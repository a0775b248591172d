//! The plant state declared once: the `plant_state!` table (name, SI unit, observation unit and
//! scale, part, plausible range, and for a value the sub-steps evolve its place in the
//! period's `Work`) from which [`PlantState`], its storage order, the full observation, the
//! check of a restored state ([`check_state`]) and the state's passage into and out of a
//! period derive.

use super::work::Work;
use crate::error::{show, Error, Result};
use crate::parts::driveline::{DrivelineState, EnergyLedger};
use crate::parts::engine::EngineModel;
use crate::parts::line::{LineState, MAX_LINE_MODES};
use crate::scenario::params::Params;
use serde::{Deserialize, Serialize};

macro_rules! plant_state {
    (
        params $p:ident;
        $( #[doc = $doc:literal] $field:ident => $sym:literal, $unit:literal, $obs:expr, $part:ident,
           in [$lo:expr, $hi:expr] $why:literal $(at $($at:ident).+)?, )*
    ) => {
        /// Complete state of one plant, plus the algebraic outputs of its last sub-step.
        ///
        /// Scalars are listed in [`PlantState::NAMES`] (docs/MODEL.md symbols) and described, with
        /// units and observation scales, in [`PlantState::VARIABLES`]; the line's modal states
        /// follow as `line_p{i}` and `line_q{i}`.
        #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
        #[serde(default)]
        pub struct PlantState {
            $( #[doc = $doc] pub $field: f64, )*
            /// Modal states of the fluid line.
            pub line: LineState,
        }

        impl PlantState {
            /// Names of the scalar fields, in storage order.
            pub const NAMES: &'static [&'static str] = &[$($sym),*];
            /// The scalar fields in storage order: name, SI unit, observation unit and scale.
            /// The one table from which the full observation set and `clutch-sim`'s CSV
            /// columns derive.
            pub const VARIABLES: &'static [StateVariable] = &[
                $( StateVariable { name: $sym, unit: $unit, observed: $obs, part: Part::$part }, )*
            ];
            /// Number of scalars.
            pub const SCALARS: usize = [$($sym),*].len();
            /// Number of stored values: scalars then `2 × MAX_LINE_MODES` line states.
            pub const LEN: usize = Self::SCALARS + 2 * MAX_LINE_MODES;

            /// The plausible range `(lo, hi, unit and why)` of every scalar, in storage order,
            /// of a plant with parameters `p`: the hard limits the plant keeps (end stops, the
            /// current range, no cavitation in the chamber) and otherwise bounds far beyond
            /// anything an engagement reaches.
            pub fn ranges($p: &Params) -> [(f64, f64, &'static str); Self::SCALARS] {
                [$( ($lo, $hi, $why), )*]
            }

            /// Puts the values a period evolves (the rows `at` a place of [`Work`]) into `w`.
            #[inline]
            pub(super) fn store(&self, w: &mut Work) {
                $( $( w.$($at).+ = self.$field; )? )*
            }

            /// Takes the values a period evolves (the rows `at` a place of [`Work`]) from `w`.
            #[inline]
            pub(super) fn load(&mut self, w: &Work) {
                $( $( self.$field = w.$($at).+; )? )*
            }

            /// Builds a state from its values in storage order.
            #[inline]
            pub fn read(mut value: impl FnMut(usize) -> f64) -> Self {
                let mut k = 0;
                let mut next = || { k += 1; value(k - 1) };
                let mut s = Self { $( $field: next(), )* line: LineState::default() };
                for i in 0..MAX_LINE_MODES { s.line.p[i] = next(); }
                for i in 0..MAX_LINE_MODES { s.line.q[i] = next(); }
                s
            }

            /// Visits every value in storage order.
            #[inline]
            pub fn write(&self, mut put: impl FnMut(usize, f64)) {
                let mut k = 0;
                $( put(k, self.$field); k += 1; )*
                for i in 0..MAX_LINE_MODES { put(k + i, self.line.p[i]); }
                for i in 0..MAX_LINE_MODES { put(k + MAX_LINE_MODES + i, self.line.q[i]); }
            }
        }
    };
}

/// One scalar of [`PlantState`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateVariable {
    /// Name (docs/MODEL.md symbol).
    pub name: &'static str,
    /// SI unit.
    pub unit: &'static str,
    /// Unit and scale (SI value per unit) of its entry in the full observation and in the
    /// trajectory CSV; `None` for the bookkeeping outputs (energy ledger, wheel acceleration).
    pub observed: Option<(&'static str, f64)>,
    /// The part of the model it belongs to: the optional parts' variables are observed (and
    /// written to the CSV) only when the part is enabled.
    pub part: Part,
}

/// Parts of the model whose state variables are observed only when enabled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    /// Always present.
    Core,
    /// The map engine and the TCU (`engine.model = "map"`).
    Engine,
}

impl Part {
    /// Whether the part is enabled in `params`.
    pub fn enabled(self, params: &Params) -> bool {
        match self {
            Part::Core => true,
            Part::Engine => params.engine.model == EngineModel::Map,
        }
    }
}

/// Units and scales of the line's modal states `line_p{i}`, `line_q{i}` (SI unit,
/// observation unit, scale).
pub const LINE_MODE_UNITS: [(&str, &str, &str, f64); 2] = [
    ("line_p", "Pa", "bar", 1e5),
    ("line_q", "m³/s", "1e-4 m³/s", 1e-4),
];

plant_state! {
    params p;
    /// `t` \[s\], simulated time.
    t => "t", "s", Some(("s", 1.0)), Core,
        in [0.0, 1e9] "s, simulated time",
    /// `i_c` \[A\], coil current applied over the last period (clipped to the range).
    i_c => "i_c", "A", Some(("A", 1.0)), Core,
        in [p.solenoid.current_min, p.solenoid.current_max] "A, the coil current range",
    /// `f_m` \[N\], magnet force.
    f_m => "f_m", "N", Some(("10 N", 10.0)), Core,
        in [-1e5, 1e5] "N" at f_m,
    /// `x_v` \[m\], spool position (positive towards fill).
    x_v => "x_v", "m", Some(("mm", 1e-3)), Core,
        in [-p.valve.stroke, p.valve.stroke] "m, between the spool's end stops ±stroke" at spool.x,
    /// `v_v` \[m/s\], spool velocity.
    v_v => "v_v", "m/s", Some(("m/s", 1.0)), Core,
        in [-100.0, 100.0] "m/s" at spool.v,
    /// `q_1` \[m³/s\], valve flow into the line.
    q_1 => "q_1", "m³/s", Some(("1e-4 m³/s", 1e-4)), Core,
        in [-1.0, 1.0] "m³/s" at q_1,
    /// `p_1` \[Pa\], line inlet pressure.
    p_1 => "p_1", "Pa", Some(("bar", 1e5)), Core,
        in [-1e7, pressure_max(p)] "Pa, far below vapour to 10 × supply" at p_1,
    /// `q_2` \[m³/s\], line flow into the chamber.
    q_2 => "q_2", "m³/s", Some(("1e-4 m³/s", 1e-4)), Core,
        in [-1.0, 1.0] "m³/s" at q_2,
    /// `p_2` \[Pa\], chamber pressure.
    p_2 => "p_2", "Pa", Some(("bar", 1e5)), Core,
        in [p.valve.tank_pressure, pressure_max(p)] "Pa, from tank pressure (no cavitation) to 10 × supply" at p_2,
    /// `x_c1` \[m\], bearing position (positive opening).
    x_c1 => "x_c1", "m", Some(("mm", 1e-3)), Core,
        in [0.0, p.actuator.bearing_travel] "m, between the bearing's end stops" at bearing.x,
    /// `v_c1` \[m/s\], bearing velocity.
    v_c1 => "v_c1", "m/s", Some(("m/s", 1.0)), Core,
        in [-100.0, 100.0] "m/s" at bearing.v,
    /// `f_b` \[N\], Belleville force at the bearing.
    f_b => "f_b", "N", Some(("kN", 1e3)), Core,
        in [-1e6, 1e6] "N" at bearing.f_b,
    /// `x_c2` \[m\], pressure-plate lift (0 = fully clamped).
    x_c2 => "x_c2", "m", Some(("mm", 1e-3)), Core,
        in [-p.plate.lift_stop, p.plate.lift_stop] "m, below the lift stop" at plate.x,
    /// `v_c2` \[m/s\], plate velocity.
    v_c2 => "v_c2", "m/s", Some(("m/s", 1.0)), Core,
        in [-100.0, 100.0] "m/s" at plate.v,
    /// `n_c` \[N\], clamp load.
    n_c => "n_c", "N", Some(("kN", 1e3)), Core,
        in [0.0, 1e8] "N, a clamp load",
    /// `μ` \[-\], friction coefficient.
    mu => "mu", "-", Some(("-", 1.0)), Core,
        in [-10.0, 10.0] "-",
    /// `T_c` \[N m\], clutch torque.
    t_c => "T_c", "N m", Some(("100 N m", 100.0)), Core,
        in [-1e5, 1e5] "N m",
    /// `ω_e` \[rad/s\], engine speed.
    omega_e => "omega_e", "rad/s", Some(("100 rad/s", 100.0)), Core,
        in [-1e4, 1e4] "rad/s (95 000 rpm)" at dl.omega_e,
    /// `ω_c2` \[rad/s\], disc speed.
    omega_c2 => "omega_c2", "rad/s", Some(("100 rad/s", 100.0)), Core,
        in [-1e4, 1e4] "rad/s (95 000 rpm)" at dl.omega_c2,
    /// `ω_g` \[rad/s\], gearbox input speed.
    omega_g => "omega_g", "rad/s", Some(("100 rad/s", 100.0)), Core,
        in [-1e4, 1e4] "rad/s (95 000 rpm)" at dl.omega_g,
    /// `ω_w` \[rad/s\], wheel speed.
    omega_w => "omega_w", "rad/s", Some(("100 rad/s", 100.0)), Core,
        in [-1e4, 1e4] "rad/s (95 000 rpm)" at dl.omega_w,
    /// `θ_cg` \[rad\], main-shaft twist.
    theta_cg => "theta_cg", "rad", Some(("0.1 rad", 0.1)), Core,
        in [-1e3, 1e3] "rad" at dl.theta_cg,
    /// `θ_gw` \[rad\], drive-shaft twist.
    theta_gw => "theta_gw", "rad", Some(("0.1 rad", 0.1)), Core,
        in [-1e3, 1e3] "rad" at dl.theta_gw,
    /// `ω̇_w` \[rad/s²\], wheel acceleration over the last driveline sub-step `H`.
    wheel_accel => "wheel_accel", "rad/s²", None, Core,
        in [-1e7, 1e7] "rad/s²",
    /// `∫T_e·ω_e dt` \[J\].
    engine_work => "engine_work", "J", None, Core,
        in [-1e12, 1e12] "J" at ledger.engine_work,
    /// `∫T_c·ω_rel dt` \[J\].
    friction_loss => "friction_loss", "J", None, Core,
        in [-1e12, 1e12] "J" at ledger.friction_loss,
    /// Viscous losses of shafts and gearbox \[J\].
    damping_loss => "damping_loss", "J", None, Core,
        in [-1e12, 1e12] "J" at ledger.damping_loss,
    /// Work against the road load \[J\].
    road_work => "road_work", "J", None, Core,
        in [-1e12, 1e12] "J" at ledger.road_work,
    /// `T_e` \[N m\], delivered engine torque (held: `scenario.engine_torque`).
    t_e => "T_e", "N m", Some(("100 N m", 100.0)), Engine,
        in [-1e5, 1e5] "N m",
    /// `T_req` \[N m\], engine torque request of the last period (TCU or agent).
    t_req => "T_req", "N m", Some(("100 N m", 100.0)), Engine,
        in [-1e5, 1e5] "N m",
    /// `T_air` \[N m\], air-path torque of the engine (the lagged command).
    t_air => "T_air", "N m", Some(("100 N m", 100.0)), Engine,
        in [-1e5, 1e5] "N m",
    /// Fuel cut by the rev limiter (1) or not (0).
    fuel_cut => "fuel_cut", "-", Some(("-", 1.0)), Engine,
        in [0.0, 1.0] "-, a flag",
    /// Integral part of the idle governor \[N m\].
    governor => "governor", "N m", Some(("100 N m", 100.0)), Engine,
        in [-1e5, 1e5] "N m" at engine.governor,
    /// How long the TCU has seen the slip below its lock threshold \[s\].
    tcu_lock_time => "tcu_lock_time", "s", Some(("s", 1.0)), Engine,
        in [0.0, 1e9] "s",
    /// Time since the TCU confirmed lock-up \[s\] (−1 before).
    tcu_since_lock => "tcu_since_lock", "s", Some(("s", 1.0)), Engine,
        in [-1.0, 1e9] "s (-1 before lock-up)",
    /// Start of the TCU's restoration ramp \[N m\].
    tcu_ramp_from => "tcu_ramp_from", "N m", Some(("100 N m", 100.0)), Engine,
        in [-1e5, 1e5] "N m",
    /// `T_s` \[°C\], temperature of the friction surfaces.
    temp_surface => "temp_surface", "°C", Some(("100 °C", 100.0)), Core,
        in [-60.0, 1200.0] "°C, below cast iron's melting point",
    /// `T_b` \[°C\], temperature of pressure plate and flywheel.
    temp_body => "temp_body", "°C", Some(("100 °C", 100.0)), Core,
        in [-60.0, 1200.0] "°C, below cast iron's melting point",
    /// Heat convected from the body node to the housing \[J\].
    heat_convected => "heat_convected", "J", None, Core,
        in [-1e12, 1e12] "J",
}

impl PlantState {
    /// Index of a scalar by its name in [`PlantState::NAMES`].
    pub fn index_of(name: &str) -> Option<usize> {
        Self::NAMES.iter().position(|n| *n == name)
    }

    /// The driveline part.
    pub fn driveline(&self) -> DrivelineState {
        DrivelineState {
            omega_e: self.omega_e,
            omega_c2: self.omega_c2,
            omega_g: self.omega_g,
            omega_w: self.omega_w,
            theta_cg: self.theta_cg,
            theta_gw: self.theta_gw,
        }
    }

    /// The energy ledger part.
    pub fn ledger(&self) -> EnergyLedger {
        EnergyLedger {
            engine_work: self.engine_work,
            friction_loss: self.friction_loss,
            damping_loss: self.damping_loss,
            road_work: self.road_work,
        }
    }

    /// Whether every value is finite.
    pub fn is_finite(&self) -> bool {
        let mut ok = true;
        self.write(|_, v| ok &= v.is_finite());
        ok
    }
}

/// Largest plausible pressure \[Pa\] in the line and the chamber: 10 × supply, plus 100 bar.
fn pressure_max(p: &Params) -> f64 {
    10.0 * p.valve.supply_pressure + 1e7
}

/// The range of a line mode beyond `line.modes`: the plant keeps those entries at zero.
const UNUSED_MODE: (f64, f64, &str) = (0.0, 0.0, "(a mode beyond line.modes)");

/// Checks a plant state as a new one would be (a restored snapshot): every value finite and
/// within its range ([`PlantState::ranges`]), the line's modal states within the same pressure and flow bounds
/// (exactly zero beyond `line.modes`).
/// The error names the variable (`x_v`, `line_p[2]`) and says its range.
pub fn check_state(s: &PlantState, p: &Params) -> Result<()> {
    let scalars = PlantState::ranges(p);
    let n = PlantState::SCALARS;
    let mode = |i: usize, range| if i < p.line.modes { range } else { UNUSED_MODE };
    let mut result = Ok(());
    s.write(|k, value| {
        let range = match k {
            k if k < n => scalars[k],
            k if k < n + MAX_LINE_MODES => mode(k - n, (-1e7, pressure_max(p), "Pa")),
            k => mode(k - n - MAX_LINE_MODES, (-1.0, 1.0, "m³/s")),
        };
        // NaN fails the comparison too.
        if result.is_ok() && !(range.0..=range.1).contains(&value) {
            let name = match k {
                k if k < n => PlantState::NAMES[k].to_string(),
                k if k < n + MAX_LINE_MODES => format!("line_p[{}]", k - n),
                k => format!("line_q[{}]", k - n - MAX_LINE_MODES),
            };
            let (lo, hi, why) = range;
            result = Err(Error::input(
                name,
                format!(
                    "{} is outside its plausible range [{lo}, {hi}] {why}",
                    show(value)
                ),
            ));
        }
    });
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::task::Task;

    #[test]
    fn every_state_variable_has_a_range() {
        let p = Params::default();
        for (name, (lo, hi, why)) in PlantState::NAMES.iter().zip(PlantState::ranges(&p)) {
            assert!(lo < hi && !why.is_empty(), "{name}");
        }
    }

    /// The states of real episodes (every task, each actuator start, randomised plants) are
    /// plausible; absurd ones are not, with the variable named.
    #[test]
    fn reached_states_pass_and_absurd_ones_are_named() {
        use crate::plant::model::PlantModel;
        use crate::scenario::randomization::Randomization;
        use crate::scenario::task::InitialActuator;
        let mut rng = crate::rng::env_rng(3, 0);
        for task in Task::ALL {
            for initial in [
                InitialActuator::Closed,
                InitialActuator::Open,
                InitialActuator::KissPoint,
            ] {
                let mut p = Randomization::for_task(task)
                    .sample(&Params::for_task(task), &mut rng)
                    .unwrap();
                p.scenario.initial_actuator = initial;
                let m = PlantModel::new(p.clone(), 1e-3).unwrap();
                let mut s = m.initial_state();
                for k in 0..1500 {
                    // Fill, hold, dump: every stop and the pressure extremes.
                    let i_c = [1.5, 0.75, 0.0][(k / 100) % 3];
                    m.step(&mut s, i_c);
                    check_state(&s, &p).unwrap_or_else(|e| panic!("{task:?} {k}: {e}"));
                }
            }
        }
        let p = Params::default();
        let s = PlantModel::new(p.clone(), 1e-3).unwrap().initial_state();
        for (edit, needle) in [
            (
                (|s: &mut PlantState| s.omega_e = 1e308) as fn(&mut PlantState),
                "omega_e",
            ),
            (|s| s.x_v = 0.01, "x_v"),
            (|s| s.p_2 = -50e5, "p_2"),
            (|s| s.temp_surface = 5000.0, "temp_surface"),
            (|s| s.omega_w = -2e4, "omega_w"),
            (|s| s.line.p[3] = 1e300, "line_p[3]"),
            // The default line has 6 modes: entries 6 and 7 must stay zero.
            (|s| s.line.q[7] = 1e-9, "line_q[7]"),
            (|s| s.t = -1.0, "`t`"),
        ] {
            let mut bad = s;
            edit(&mut bad);
            let e = check_state(&bad, &p).unwrap_err().to_string();
            assert!(e.contains(needle) && e.contains("plausible range"), "{e}");
        }
    }
}
