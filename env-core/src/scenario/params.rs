//! All parameters of one plant and its scenario, assembled from the parts' own ([`Params`]),
//! with the file formats, the task presets and the validation of the whole.
//!
//! Each part declares its parameters beside its model (`crate::parts`); every field documents its symbol in `docs/MODEL.md`, its unit, its default and where the default
//! comes from: **S** read in a public source, **L** textbook value, **R** physically reasoned
//! estimate (kept because the behaviour it yields is sensible; see the consistency tests).
//! Files (TOML or JSON) may give any subset of fields; the rest keep their defaults. Unknown
//! fields are rejected, and [`Params::validate`] reports every bad field with its reason.

use crate::error::{Error, Result, Validator};
use serde::{Deserialize, Serialize};
use std::path::Path;

// The parts' parameters, under the paths the fronts have always named them by.
pub use super::task::{InitialActuator, ScenarioParams, Task};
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

/// All parameters of one plant and its scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// Proportional solenoid (docs/MODEL.md eq. 6).
    pub solenoid: SolenoidParams,
    /// Spool valve and orifices (eqs. 1-2, 7).
    pub valve: ValveParams,
    /// Hydraulic fluid.
    pub fluid: FluidParams,
    /// Fluid line between valve and chamber (eq. 8).
    pub line: LineParams,
    /// Slave chamber, release bearing and Belleville spring (eqs. 9, 10, 12).
    pub actuator: ActuatorParams,
    /// Pressure plate, cushion spring and lining contact (eqs. 11, 13).
    pub plate: PlateParams,
    /// Friction torque (eqs. 14-16), with its speed slope and fade (docs/MODEL.md §6.5).
    pub friction: FrictionParams,
    /// Lining heat: two thermal nodes (docs/MODEL.md §6.5).
    pub thermal: ThermalParams,
    /// Driveline and vehicle (eqs. 30-31).
    pub driveline: DrivelineParams,
    /// Engine (docs/MODEL.md §6): held torque (default, the paper's bench) or the engine map.
    pub engine: EngineParams,
    /// Torque management of the TCU around the engagement (docs/MODEL.md §6; map engine only).
    pub tcu: TorqueManagementParams,
    /// Initial condition and engine torque of the engagement.
    pub scenario: ScenarioParams,
    /// Integration settings.
    pub numerics: NumericsParams,
}

/// Integration settings (the scheme: `crate::plant`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NumericsParams {
    /// Largest sub-step \[s\]; a control period is split into `ceil(period/substep)` equal steps.
    /// Default 2.5e-5: the largest round divisor of 1 ms at which halving the step changes
    /// every Fig. 6 signal by < 0.1 % of its range (measured 0.067 %, see `crate::plant`).
    pub max_substep: f64,
    /// Settling tolerance of the actuation chain \[-\], relative to each chain variable's
    /// observation scale (`PlantState::VARIABLES`; e.g. 1 bar for pressures, 1 mm for
    /// positions). When the first sub-step of a period moves none of the chain's states
    /// (solenoid to plate) by more than this, the chain is settled: it is held for the rest of
    /// the period and only the driveline and engine are stepped (the chain does not depend on
    /// them). 0 steps the chain in every sub-step. Default 1e-9: the held chain then departs
    /// from the stepped one by at most `(n − 1)·1e-9` scales per period (measured effect in
    /// `tests/settled_chain.rs`).
    pub settle_tolerance: f64,
    /// Largest driveline sub-step `H` \[s\]: the driveline and the engine are stepped with
    /// `H = k·h`, `k` the largest divisor of the period's sub-step count with `k·h` at most
    /// this, under the mean clamp load of the `k` actuation-chain sub-steps it spans (the
    /// chain does not depend on them). A value at or below `max_substep` steps them with the
    /// chain (`k = 1`, the single-rate scheme). Default 5e-5 (`k = 2` at the default `h`):
    /// against `k = 1` no Fig. 6 or upshift signal moves by more than 0.035 % of its range;
    /// 1e-4 (`k = 4`) still converges but moves `T_c` at lock-up by 0.11 % (`crate::plant`).
    pub max_driveline_substep: f64,
}

impl Default for NumericsParams {
    fn default() -> Self {
        Self {
            max_substep: 2.5e-5,
            settle_tolerance: 1e-9,
            max_driveline_substep: 5e-5,
        }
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
    /// [`Task`]).
    pub fn initial_speeds(&self) -> (f64, f64) {
        let sc = &self.scenario;
        let d = &self.driveline;
        let shaft = |gear: usize| {
            sc.vehicle_speed * d.gear_ratios[gear - 1] * d.final_drive / d.tyre_radius
        };
        match sc.task {
            Task::Engagement => (sc.engine_speed, sc.engine_speed - sc.slip_speed),
            Task::Upshift => (shaft(sc.gear - 1), shaft(sc.gear)),
            Task::Downshift => (shaft(sc.gear + 1), shaft(sc.gear)),
            Task::Launch => (self.engine.idle_speed, 0.0),
        }
    }

    /// The preset parameters of a task (docs/MODEL.md §6): the map engine with the TCU, and
    ///
    /// | task | gear | start | demand | actuator |
    /// |---|---|---|---|---|
    /// | `engagement` | the default parameters (held torque) | | | |
    /// | `upshift` | 2 → 3 | 15 m/s (ω_e 440, ω_c2 280 rad/s) | 60 %, torque cut and synchronising request −30 N m, restored over 0.25 s | open |
    /// | `downshift` | 4 → 3 | 15 m/s (ω_e 206, ω_c2 280 rad/s) | 60 % (power-on), no intervention | open |
    /// | `launch` | 1 | at rest, engine at idle (84 rad/s) | 0 → 70 % in 0.2 s, no intervention | open |
    pub fn for_task(task: Task) -> Self {
        let mut p = Params::default();
        if task == Task::Engagement {
            return p;
        }
        p.engine.model = EngineModel::Map;
        p.scenario.task = task;
        match task {
            Task::Engagement => {}
            Task::Upshift => {
                p.scenario.gear = 3;
                p.scenario.vehicle_speed = 15.0;
                p.scenario.demand = 0.6;
            }
            Task::Downshift => {
                p.scenario.gear = 3;
                p.scenario.vehicle_speed = 15.0;
                p.scenario.demand = 0.6;
                p.tcu.intervention = false;
            }
            Task::Launch => {
                p.scenario.gear = 1;
                p.scenario.vehicle_speed = 0.0;
                p.scenario.demand = 0.7;
                p.scenario.demand_rise_time = 0.2;
                p.tcu.intervention = false;
            }
        }
        p
    }

    /// Checks every field; reports all bad ones at once: signs, definitions and relations
    /// here, the physically plausible range of every number in [`super::plausible`].
    pub fn validate(&self) -> Result<()> {
        let mut v = Validator::new();
        v.scope("solenoid", |v| {
            let s = &self.solenoid;
            v.positive("force_constant", s.force_constant);
            v.positive("time_constant", s.time_constant);
            v.positive("resistance", s.resistance);
            v.finite("current_min", s.current_min);
            if v.finite("current_max", s.current_max) && s.current_max <= s.current_min {
                v.fail("current_max", s.current_max, "must exceed current_min");
            }
        });
        v.scope("valve", |v| {
            let s = &self.valve;
            v.positive("spool_mass", s.spool_mass);
            v.positive("spring_rate", s.spring_rate);
            v.finite("preload", s.preload);
            v.non_negative("damping", s.damping);
            v.positive("stroke", s.stroke);
            v.finite("fill_overlap", s.fill_overlap);
            v.finite("dump_overlap", s.dump_overlap);
            if s.dump_overlap > s.fill_overlap {
                v.fail(
                    "dump_overlap",
                    s.dump_overlap,
                    format!(
                        "dead zone inverted: must not exceed fill_overlap = {}",
                        s.fill_overlap
                    ),
                );
            }
            if s.fill_overlap >= s.stroke || s.dump_overlap <= -s.stroke {
                v.fail(
                    "fill_overlap",
                    format!("[{}, {}]", s.dump_overlap, s.fill_overlap),
                    format!("dead zone must lie inside the stroke ±{}", s.stroke),
                );
            }
            v.positive("area_gradient", s.area_gradient);
            v.positive("port_area_max", s.port_area_max);
            v.finite("discharge_coefficient", s.discharge_coefficient);
            v.finite("flow_force_coefficient", s.flow_force_coefficient);
            v.finite("tank_pressure", s.tank_pressure);
            if v.finite("supply_pressure", s.supply_pressure)
                && s.supply_pressure <= s.tank_pressure
            {
                v.fail(
                    "supply_pressure",
                    s.supply_pressure,
                    "must exceed tank_pressure",
                );
            }
            v.positive("laminar_pressure", s.laminar_pressure);
        });
        v.scope("fluid", |v| {
            let s = &self.fluid;
            v.finite("temperature", s.temperature);
            v.positive("density", s.density);
            v.positive("kinematic_viscosity", s.kinematic_viscosity);
            // Its lower bound (the Walther law's) is in the plausible table.
            if v.finite("kinematic_viscosity_100", s.kinematic_viscosity_100)
                && s.kinematic_viscosity_100 >= s.kinematic_viscosity
            {
                v.fail(
                    "kinematic_viscosity_100",
                    s.kinematic_viscosity_100,
                    format!(
                        "must be below kinematic_viscosity = {} m²/s (oil thins when hot)",
                        s.kinematic_viscosity
                    ),
                );
            }
            v.positive("line_bulk_modulus", s.line_bulk_modulus);
            v.positive("chamber_bulk_modulus", s.chamber_bulk_modulus);
            v.finite(
                "bulk_modulus_temperature_coefficient",
                s.bulk_modulus_temperature_coefficient,
            );
        });
        v.scope("line", |v| {
            let s = &self.line;
            v.positive("length", s.length);
            v.positive("inner_radius", s.inner_radius);
        });
        v.scope("actuator", |v| {
            let s = &self.actuator;
            v.positive("piston_area", s.piston_area);
            v.positive("dead_volume", s.dead_volume);
            v.positive("bearing_mass", s.bearing_mass);
            v.non_negative("bearing_damping", s.bearing_damping);
            v.positive("bearing_travel", s.bearing_travel);
            v.positive("lever_ratio", s.lever_ratio);
            s.belleville_engage.validate(v, "belleville_engage");
            s.belleville_disengage.validate(v, "belleville_disengage");
            let (e, c) = (&s.belleville_engage, &s.belleville_disengage);
            if v.errors_empty() {
                for (i, &x) in e.x.iter().chain(&c.x).enumerate() {
                    if c.eval(x) > e.eval(x) + 1e-9 {
                        v.fail(
                            "belleville_disengage",
                            format!("{} N at x = {x} m (point {i})", c.eval(x)),
                            format!("must not exceed belleville_engage = {} N there", e.eval(x)),
                        );
                        break;
                    }
                }
            }
        });
        v.scope("plate", |v| {
            let s = &self.plate;
            v.positive("mass", s.mass);
            v.non_negative("damping", s.damping);
            v.positive("lining_stiffness", s.lining_stiffness);
            v.positive("kiss_travel", s.kiss_travel);
            v.finite("contact_damping", s.contact_damping);
            v.finite("kiss_point_offset", s.kiss_point_offset);
            if v.finite("lift_stop", s.lift_stop) && s.lift_stop <= s.contact_position() {
                v.fail(
                    "lift_stop",
                    s.lift_stop,
                    "must exceed kiss_travel (the plate must lift clear)",
                );
            }
            s.cushion.validate(v, "cushion");
        });
        v.scope("friction", |v| {
            let s = &self.friction;
            v.positive("radius", s.radius);
            v.positive("stick_speed", s.stick_speed);
            v.positive("scale", s.scale);
            v.positive("max_sliding_speed", s.max_sliding_speed);
            v.finite("slope", s.slope);
            v.finite("fade_temperature", s.fade_temperature);
            v.finite("fade_rate", s.fade_rate);
            for (i, c) in s.coefficients.iter().enumerate() {
                v.finite(&format!("coefficients[{i}]"), *c);
            }
            // μ must stay positive over any slip an engagement can reach (0..1000 rad/s).
            if s.coefficients.iter().all(|c| c.is_finite()) && s.scale.is_finite() {
                if let Some(w) = (0..=1000).map(f64::from).find(|&w| s.mu(w) <= 0.0) {
                    v.fail(
                        "coefficients",
                        format!("{:?}", s.coefficients),
                        format!("μ ≤ 0 at ω_rel = {w} rad/s"),
                    );
                }
            }
        });
        v.scope("thermal", |v| {
            let t = &self.thermal;
            for (name, value) in [
                ("surface_capacity", t.surface_capacity),
                ("body_capacity", t.body_capacity),
                ("conductance", t.conductance),
                ("convection", t.convection),
                ("housing_temperature", t.housing_temperature),
                ("initial_temperature", t.initial_temperature),
            ] {
                v.finite(name, value);
            }
        });
        v.scope("driveline", |v| {
            let s = &self.driveline;
            v.positive("engine_inertia", s.engine_inertia);
            v.positive("disc_inertia", s.disc_inertia);
            v.positive("gearbox_inertia", s.gearbox_inertia);
            v.non_negative("gearbox_damping", s.gearbox_damping);
            v.positive("main_shaft_stiffness", s.main_shaft_stiffness);
            v.non_negative("main_shaft_damping", s.main_shaft_damping);
            v.positive("drive_shaft_stiffness", s.drive_shaft_stiffness);
            v.non_negative("drive_shaft_damping", s.drive_shaft_damping);
            if s.gear_ratios.is_empty() {
                v.fail("gear_ratios", "[]", "needs at least one gear");
            }
            for (i, r) in s.gear_ratios.iter().enumerate() {
                v.positive(&format!("gear_ratios[{i}]"), *r);
            }
            v.positive("final_drive", s.final_drive);
            v.non_negative("wheel_inertia", s.wheel_inertia);
            v.positive("tyre_radius", s.tyre_radius);
            v.positive("vehicle_mass", s.vehicle_mass);
            v.non_negative("rolling_coefficient", s.rolling_coefficient);
            v.non_negative("drag_area", s.drag_area);
            v.non_negative("air_density", s.air_density);
            v.finite("grade", s.grade);
        });
        v.scope("scenario", |v| {
            let s = &self.scenario;
            if s.gear == 0 || s.gear > self.driveline.gear_ratios.len() {
                v.fail(
                    "gear",
                    s.gear,
                    format!("must lie in 1..={}", self.driveline.gear_ratios.len()),
                );
            }
            v.finite("engine_torque", s.engine_torque);
            v.positive("engine_speed", s.engine_speed);
            v.finite("demand", s.demand);
            v.finite("demand_rise_time", s.demand_rise_time);
            v.finite("vehicle_speed", s.vehicle_speed);
            let gears = self.driveline.gear_ratios.len();
            match s.task {
                Task::Upshift if s.gear < 2 => {
                    v.fail("gear", s.gear, "an upshift ends in gear 2 or higher");
                }
                Task::Downshift if s.gear >= gears => {
                    v.fail(
                        "gear",
                        s.gear,
                        format!("a downshift ends below the top gear {gears}"),
                    );
                }
                Task::Upshift | Task::Downshift if s.vehicle_speed <= 0.0 => {
                    v.fail(
                        "vehicle_speed",
                        s.vehicle_speed,
                        "a shift needs a moving vehicle (> 0)",
                    );
                }
                _ => {}
            }
            if s.task == Task::Engagement
                && v.finite("slip_speed", s.slip_speed)
                && s.engine_speed - s.slip_speed <= 0.0
            {
                v.fail(
                    "slip_speed",
                    s.slip_speed,
                    "disc speed engine_speed - slip_speed must be > 0",
                );
            }
        });
        v.scope("engine", |v| {
            let e = &self.engine;
            e.full_load.validate(v, "full_load");
            v.non_negative("drag_constant", e.drag_constant);
            v.non_negative("drag_slope", e.drag_slope);
            v.positive("rise_time_constant", e.rise_time_constant);
            v.positive("fall_time_constant", e.fall_time_constant);
            v.positive("limiter_restore_speed", e.limiter_restore_speed);
            if v.finite("limiter_cut_speed", e.limiter_cut_speed)
                && e.limiter_cut_speed <= e.limiter_restore_speed
            {
                v.fail(
                    "limiter_cut_speed",
                    e.limiter_cut_speed,
                    "must exceed limiter_restore_speed (hysteresis)",
                );
            }
            v.positive("idle_speed", e.idle_speed);
            v.non_negative("idle_gain", e.idle_gain);
            v.non_negative("idle_integral_gain", e.idle_integral_gain);
            v.non_negative("idle_torque_max", e.idle_torque_max);
            v.non_negative("stall_speed", e.stall_speed);
            if e.stall_speed >= e.idle_speed {
                v.fail("stall_speed", e.stall_speed, "must be below idle_speed");
            }
        });
        v.scope("tcu", |v| {
            let t = &self.tcu;
            v.finite("cut_torque", t.cut_torque);
            v.finite("sync_torque", t.sync_torque);
            v.positive("lock_slip", t.lock_slip);
            v.non_negative("lock_hold", t.lock_hold);
            v.non_negative("restore_time", t.restore_time);
        });
        v.scope("numerics", |v| {
            v.finite("max_substep", self.numerics.max_substep);
            v.non_negative("settle_tolerance", self.numerics.settle_tolerance);
            v.finite("max_driveline_substep", self.numerics.max_driveline_substep);
        });
        // Every number within its physically plausible range (one table), except the fields
        // already reported above.
        super::plausible::check(self, &mut v);
        v.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
            "valve.spool_mass = -1: must be > 0",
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
