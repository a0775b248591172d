//! All parameters of one plant and its scenario, assembled from the parts' own ([`Params`]),
//! with the file formats, the task presets and the validation of the whole.
//!
//! Each part declares its parameters once, as a table beside its model (`crate::parts`, the
//! macro of [`crate::declare`]): every field with its symbol in `docs/MODEL.md`, its unit, its
//! default, its plausible range and where the default comes from: **S** read in a public
//! source, **L** textbook value, **R** physically reasoned estimate (kept because the
//! behaviour it yields is sensible; see the consistency tests), **P** the paper.
//! Files (TOML or JSON) may give any subset of fields; the rest keep their defaults. Unknown
//! fields are rejected, and [`Params::validate`] reports every bad field with its reason.

use crate::declare::{parameters, range, Field, Range};
use crate::error::{Error, Result, Validator};
use serde::{Deserialize, Serialize};
use std::path::Path;

// The parts' parameters, under the paths the fronts have always named them by.
pub use super::task::{InitialActuator, ScenarioParams, Start, Task};
pub use crate::parts::actuator::ActuatorParams;
pub use crate::parts::driveline::{DrivelineParams, GRAVITY};
pub use crate::parts::engine::{EngineModel, EngineParams};
pub use crate::parts::fluid::{
    walther, FluidParams, HOT_REFERENCE_TEMPERATURE, REFERENCE_TEMPERATURE,
};
pub use crate::parts::friction::{FrictionParams, MIN_FADED_MU};
pub use crate::parts::line::{LineParams, MAX_LINE_MODES};
pub use crate::parts::plate::PlateParams;
pub use crate::parts::solenoid::SolenoidParams;
pub use crate::parts::tcu::TorqueManagementParams;
pub use crate::parts::thermal::ThermalParams;
pub use crate::parts::valve::ValveParams;

/// Declares [`Params`] from its sections (field, type, doc): the struct and what is derived
/// from the sections' own declarations, the check of every section in its scope and the
/// lookup of a declared field.
macro_rules! sections {
    ($( #[doc = $doc:literal] $name:ident: $ty:ty, )*) => {
        /// All parameters of one plant and its scenario.
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
        #[serde(default, deny_unknown_fields)]
        pub struct Params {
            $( #[doc = $doc] pub $name: $ty, )*
        }

        impl Params {
            /// Every section's name and declared fields, in file order (what the docs check
            /// reads).
            pub fn sections() -> Vec<(&'static str, &'static [Field])> {
                vec![$( (stringify!($name), <$ty>::FIELDS), )*]
            }

            /// Records in `v` every bad field of every section (its own range and relations).
            fn check_sections(&self, v: &mut Validator) {
                $( v.scope(stringify!($name), |v| self.$name.check(v)); )*
            }
        }
    };
}

sections! {
    /// Proportional solenoid (docs/MODEL.md eq. 6).
    solenoid: SolenoidParams,
    /// Spool valve and orifices (eqs. 1-2, 7).
    valve: ValveParams,
    /// Hydraulic fluid.
    fluid: FluidParams,
    /// Fluid line between valve and chamber (eq. 8).
    line: LineParams,
    /// Slave chamber, release bearing and Belleville spring (eqs. 9, 10, 12).
    actuator: ActuatorParams,
    /// Pressure plate, cushion spring and lining contact (eqs. 11, 13).
    plate: PlateParams,
    /// Friction torque (eqs. 14-16), with its speed slope and fade (docs/MODEL.md §6.5).
    friction: FrictionParams,
    /// Lining heat: two thermal nodes (docs/MODEL.md §6.5).
    thermal: ThermalParams,
    /// Driveline and vehicle (eqs. 30-31).
    driveline: DrivelineParams,
    /// Engine (docs/MODEL.md §6): held torque (default, the paper's bench) or the engine map.
    engine: EngineParams,
    /// Torque management of the TCU around the engagement (docs/MODEL.md §6; map engine only).
    tcu: TorqueManagementParams,
    /// Initial condition and engine torque of the engagement.
    scenario: ScenarioParams,
    /// Integration settings.
    numerics: NumericsParams,
}

parameters! {
    /// Integration settings (the scheme: `crate::plant`).
    pub struct NumericsParams {
        /// Largest sub-step \[s\]; a control period is split into `ceil(period/substep)` equal steps.
        /// Default 2.5e-5: the largest round divisor of 1 ms at which halving the step changes
        /// every Fig. 6 signal by < 0.1 % of its range (measured 0.067 %, see `crate::plant`).
        max_substep: f64 = 2.5e-5, "–",
            range(1e-7, 1e-3, "s", "default 2.5e-5; converged below 5e-5");
        /// Settling tolerance of the actuation chain \[-\], relative to each chain variable's
        /// observation scale (`PlantState::VARIABLES`; e.g. 1 bar for pressures, 1 mm for
        /// positions). When the first sub-step of a period moves none of the chain's states
        /// (solenoid to plate) by more than this, the chain is settled: it is held for the rest of
        /// the period and only the driveline and engine are stepped (the chain does not depend on
        /// them). 0 steps the chain in every sub-step. Default 1e-9: the held chain then departs
        /// from the stepped one by at most `(n − 1)·1e-9` scales per period (measured effect in
        /// `tests/settled_chain.rs`).
        settle_tolerance: f64 = 1e-9, "–",
            range(0.0, 1e-6, "-", "default 1e-9; 0 = never hold the chain");
        /// Largest driveline sub-step `H` \[s\]: the driveline and the engine are stepped with
        /// `H = k·h`, `k` the largest divisor of the period's sub-step count with `k·h` at most
        /// this, under the mean clamp load of the `k` actuation-chain sub-steps it spans (the
        /// chain does not depend on them). A value at or below `max_substep` steps them with the
        /// chain (`k = 1`, the single-rate scheme). Default 5e-5 (`k = 2` at the default `h`):
        /// against `k = 1` no Fig. 6 or upshift signal moves by more than 0.035 % of its range;
        /// 1e-4 (`k = 4`) still converges but moves `T_c` at lock-up by 0.11 % (`crate::plant`).
        max_driveline_substep: f64 = 5e-5, "–",
            range(1e-7, 1e-3, "s", "default 5e-5; 1e-4 converges, 2e-4 does not");
    }
}

/// File formats for parameters and snapshots.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// TOML.
    Toml,
    /// JSON.
    Json,
}

impl Format {
    /// The format named by a file extension (`.toml` or `.json`).
    pub fn from_path(path: &Path) -> Result<Self> {
        match path.extension().and_then(|e| e.to_str()) {
            Some("toml") => Ok(Format::Toml),
            Some("json") => Ok(Format::Json),
            _ => Err(Error::input(
                "path",
                format!("{}: extension must be .toml or .json", path.display()),
            )),
        }
    }
}

impl Params {
    /// Parses parameters from text and validates them. A leading UTF-8 byte-order mark (as
    /// some editors write) is skipped.
    pub fn from_str_as(text: &str, format: Format) -> Result<Self> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let params: Params = match format {
            Format::Toml => toml::from_str(text).map_err(|e| Error::Parse {
                what: "TOML parameters".into(),
                message: e.to_string(),
            })?,
            Format::Json => serde_json::from_str(text).map_err(|e| Error::Parse {
                what: "JSON parameters".into(),
                message: e.to_string(),
            })?,
        };
        params.validate()?;
        Ok(params)
    }

    /// Reads and validates a `.toml` or `.json` parameter file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let format = Format::from_path(path)?;
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_str_as(&text, format).map_err(|e| match e {
            Error::Parse { message, .. } => Error::Parse {
                what: path.display().to_string(),
                message,
            },
            other => other,
        })
    }

    /// Serialises to text.
    pub fn to_string_as(&self, format: Format) -> String {
        match format {
            Format::Toml => toml::to_string(self).expect("parameters serialise to TOML"),
            Format::Json => serde_json::to_string_pretty(self).expect("parameters serialise"),
        }
    }

    /// The gear ratio times the final drive: `r_g` of docs/MODEL.md.
    pub fn overall_ratio(&self) -> f64 {
        self.driveline.gear_ratios[self.scenario.gear - 1] * self.driveline.final_drive
    }

    /// `(ω_e, ω_c2)` \[rad/s\] at the start of the episode, from the scenario's task (see
    /// [`Start`]).
    pub fn initial_speeds(&self) -> (f64, f64) {
        let sc = &self.scenario;
        let d = &self.driveline;
        let shaft = |gear: usize| {
            sc.vehicle_speed * d.gear_ratios[gear - 1] * d.final_drive / d.tyre_radius
        };
        match sc.task.preset().start {
            Start::Given => (sc.engine_speed, sc.engine_speed - sc.slip_speed),
            Start::Shift { from } => (shaft(sc.gear.saturating_add_signed(from)), shaft(sc.gear)),
            Start::Standstill => (self.engine.idle_speed, 0.0),
        }
    }

    /// The preset parameters of a task ([`Task::preset`], docs/MODEL.md §6): the defaults,
    /// and for a vehicle task the map engine with the TCU and the task's scenario.
    pub fn for_task(task: Task) -> Self {
        let mut p = Params::default();
        let Some(v) = task.preset().vehicle else {
            return p;
        };
        p.engine.model = EngineModel::Map;
        p.scenario.task = task;
        p.scenario.gear = v.gear;
        p.scenario.vehicle_speed = v.vehicle_speed;
        p.scenario.demand = v.demand;
        p.scenario.demand_rise_time = v.demand_rise_time;
        p.tcu.intervention = v.intervention;
        p
    }

    /// Checks every field; reports all bad ones at once: each section's fields against their
    /// declared plausible ranges and the section's own relations, then the relations of the
    /// scenario with the other sections.
    pub fn validate(&self) -> Result<()> {
        let mut v = Validator::new();
        self.check_sections(&mut v);
        v.scope("scenario", |v| self.check_scenario(v));
        v.finish()
    }

    /// The scenario against the gearbox and the task.
    fn check_scenario(&self, v: &mut Validator) {
        let s = &self.scenario;
        let gears = self.driveline.gear_ratios.len();
        if s.gear == 0 || s.gear > gears {
            v.broken("gear", s.gear, format!("must lie in 1..={gears}"));
        }
        match s.task.preset().start {
            Start::Shift { from } => {
                let before = s.gear.checked_add_signed(from).unwrap_or(0);
                if from < 0 && before < 1 {
                    v.fail("gear", s.gear, "an upshift ends in gear 2 or higher");
                } else if from > 0 && before > gears {
                    v.fail(
                        "gear",
                        s.gear,
                        format!("a downshift ends below the top gear {gears}"),
                    );
                } else if s.vehicle_speed <= 0.0 {
                    v.fail(
                        "vehicle_speed",
                        s.vehicle_speed,
                        "a shift needs a moving vehicle (> 0)",
                    );
                }
            }
            Start::Given if s.engine_speed - s.slip_speed <= 0.0 => {
                v.broken(
                    "slip_speed",
                    s.slip_speed,
                    "disc speed engine_speed - slip_speed must be > 0",
                );
            }
            Start::Given | Start::Standstill => {}
        }
    }

    /// The plausible range of the number at the dotted `path` of the files
    /// (`valve.spool_mass`, `driveline.gear_ratios[2]`, `engine.full_load.y[0]`).
    pub fn range_of(path: &str) -> Option<Range> {
        let (section, rest) = path.split_once('.')?;
        let end = rest.find(['.', '[']).unwrap_or(rest.len());
        let (field, sub) = rest.split_at(end);
        let (_, fields) = Self::sections().into_iter().find(|(s, _)| *s == section)?;
        fields.iter().find(|f| f.name == field)?.range_at(sub)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::declare::Plausible;

    fn presets() -> Vec<Params> {
        let mut all = vec![Params::default()];
        all.extend(Task::ALL.map(Params::for_task));
        all
    }

    /// Every preset lies inside the declared ranges, every range is a range with a reason, and
    /// only the flags and names take any value.
    #[test]
    fn every_preset_lies_inside_its_declared_ranges() {
        for p in presets() {
            p.validate().unwrap();
        }
        let mut any = Vec::new();
        for (section, fields) in Params::sections() {
            for f in fields {
                let ranges = match f.plausible {
                    Plausible::Any => {
                        any.push(format!("{section}.{}", f.name));
                        vec![]
                    }
                    Plausible::In(r) => vec![r],
                    Plausible::Entries(rs) => rs.to_vec(),
                    Plausible::Table { x, y } => vec![x, y],
                };
                for r in ranges {
                    assert!(r.lo < r.hi && !r.why.is_empty(), "{section}.{}", f.name);
                }
            }
        }
        assert_eq!(
            any,
            [
                "friction.paper_torque_cap",
                "engine.model",
                "tcu.intervention",
                "scenario.initial_actuator",
                "scenario.task"
            ]
        );
    }

    #[test]
    fn absurd_values_are_refused_with_range_unit_and_reason() {
        let mut p = Params::default();
        p.valve.supply_pressure = 1e300;
        p.valve.spool_mass = 1e6;
        p.driveline.gear_ratios[1] = 500.0;
        p.actuator.belleville_engage.y[3] = 1e9;
        p.numerics.max_driveline_substep = 0.5;
        let e = p.validate().unwrap_err().to_string();
        for needle in [
            "valve.supply_pressure = 1e300: must lie in [100000, 50000000] Pa (default 45e5",
            "valve.spool_mass = 1e6: must lie in [0.001, 0.1] kg (default 8e-3",
            "driveline.gear_ratios[1] = 500: must lie in [0.2, 20] (default",
            "actuator.belleville_engage.y[3] = 1e9: must lie in",
            "numerics.max_driveline_substep = 0.5: must lie in",
        ] {
            assert!(e.contains(needle), "missing {needle:?} in {e}");
        }
    }

    /// A field that fails its sign check is not reported again as out of range.
    #[test]
    fn a_field_is_reported_once() {
        let mut p = Params::default();
        p.valve.spool_mass = -1.0;
        let Err(crate::Error::InvalidParams(errors)) = p.validate() else {
            panic!("invalid")
        };
        let n = errors
            .iter()
            .filter(|e| e.field == "valve.spool_mass")
            .count();
        assert_eq!(n, 1, "{errors:?}");
    }

    #[test]
    fn list_entries_use_their_own_range_first() {
        let range = |path: &str| Params::range_of(path);
        assert_eq!(range("friction.coefficients[2]").unwrap().unit, "s²/m²");
        assert_eq!(
            range("driveline.gear_ratios[7]"),
            range("driveline.gear_ratios[0]")
        );
        assert_eq!(range("engine.full_load.y[3]").unwrap().unit, "N m");
        assert_eq!(range("valve.spool_mass").unwrap().unit, "kg");
        assert!(range("valve.spool_mas").is_none());
        assert!(range("friction.coefficients[4]").is_none());
    }

    #[test]
    fn default_is_valid_and_roundtrips() {
        let p = Params::default();
        p.validate().unwrap();
        for f in [Format::Toml, Format::Json] {
            let q = Params::from_str_as(&p.to_string_as(f), f).unwrap();
            assert_eq!(p, q);
        }
    }

    #[test]
    fn partial_file_keeps_defaults() {
        let p = Params::from_str_as("[valve]\nspool_mass = 0.01\n", Format::Toml).unwrap();
        assert_eq!(p.valve.spool_mass, 0.01);
        assert_eq!(p.valve.spring_rate, ValveParams::default().spring_rate);
    }

    #[test]
    fn reports_every_bad_field() {
        let mut p = Params::default();
        p.valve.spool_mass = -1.0;
        p.valve.dump_overlap = 0.2e-3;
        p.fluid.density = f64::NAN;
        p.actuator.belleville_engage.x.swap(3, 4);
        p.scenario.gear = 9;
        let msg = p.validate().unwrap_err().to_string();
        for needle in [
            "valve.spool_mass = -1: must lie in [0.001, 0.1] kg",
            "valve.dump_overlap",
            "dead zone inverted",
            "fluid.density = NaN: must be finite",
            "actuator.belleville_engage.x[",
            "strictly increasing",
            "scenario.gear = 9",
        ] {
            assert!(msg.contains(needle), "missing {needle:?} in {msg}");
        }
    }

    #[test]
    fn oil_temperature_is_validated() {
        let mut p = Params::default();
        p.fluid.temperature = -60.0;
        p.fluid.kinematic_viscosity_100 = 2e-5;
        let msg = p.validate().unwrap_err().to_string();
        assert!(msg.contains("fluid.temperature = -60"), "{msg}");
        assert!(msg.contains("fluid.kinematic_viscosity_100"), "{msg}");
    }

    #[test]
    fn a_byte_order_mark_is_skipped_in_both_formats() {
        let dir = std::env::temp_dir().join(format!("env-core-bom-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (name, text) in [
            ("p.toml", "\u{feff}[valve]\nspool_mass = 0.01\n"),
            ("p.json", "\u{feff}{\"valve\": {\"spool_mass\": 0.01}}"),
        ] {
            let path = dir.join(name);
            std::fs::write(&path, text).unwrap();
            let p = Params::from_file(&path).unwrap();
            assert_eq!(p.valve.spool_mass, 0.01, "{name}");
            let format = Format::from_path(&path).unwrap();
            assert_eq!(Params::from_str_as(text, format).unwrap(), p);
        }
        std::fs::remove_dir_all(&dir).unwrap();
        // Only one mark, only at the start.
        assert!(Params::from_str_as("\u{feff}\u{feff}{}", Format::Json).is_err());
    }

    #[test]
    fn unknown_field_is_a_parse_error() {
        let e = Params::from_str_as("[valve]\nspool_mas = 0.01\n", Format::Toml).unwrap_err();
        assert!(e.to_string().contains("spool_mas"), "{e}");
    }
}
