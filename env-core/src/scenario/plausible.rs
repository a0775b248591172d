//! The physically plausible range of every plant parameter: one table, one check.
//!
//! `Params::validate` checks signs, definitions and the relations between fields (a dead
//! zone inside the stroke, stall below idle, ...); this module adds, once, that every number
//! lies in a range a real clutch, line, engine or vehicle could have. The ranges are generous
//! (roughly a tenth to ten times the default for scales, physical limits for temperatures and
//! ratios) and exist to refuse nonsense such as a supply pressure of 1e300 Pa, whose spool
//! velocities overflow, before any work.
//!
//! Rows are named by the dotted path of the field as the parameter files write it; list
//! entries by `name[]` (every entry) or `name[i]` (one entry, looked up first). A numeric field
//! without a row is a programming error caught by the tests of this module, which walk the
//! default parameters and every task preset.

use crate::error::{show, Validator};
use serde::Serialize;
use std::collections::HashMap;
use std::sync::OnceLock;

/// One plausible range: `lo ≤ value ≤ hi` in `unit`, and where it comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// Dotted path (`valve.spool_mass`, `driveline.gear_ratios[]`, `friction.coefficients[0]`).
    pub path: &'static str,
    /// Smallest plausible value.
    pub lo: f64,
    /// Largest plausible value.
    pub hi: f64,
    /// Unit of `lo` and `hi` (`-` for a pure number).
    pub unit: &'static str,
    /// Why: the default and what real parts span.
    pub why: &'static str,
}

const fn r(path: &'static str, lo: f64, hi: f64, unit: &'static str, why: &'static str) -> Range {
    Range {
        path,
        lo,
        hi,
        unit,
        why,
    }
}

/// Every plausible range (see the module docs).
#[rustfmt::skip]
pub const RANGES: &[Range] = &[
    // Solenoid.
    r("solenoid.force_constant", 1.0, 130.0, "N/A", "default 13; proportional solenoids of 1-100 N/A"),
    r("solenoid.time_constant", 5e-4, 5e-2, "s", "default 5e-3; coil force lags of 1-20 ms"),
    r("solenoid.resistance", 0.5, 70.0, "Ω", "default 7; 12 V coils of 1-50 Ω"),
    r("solenoid.current_min", -5.0, 5.0, "A", "default 0; proportional valves run 0-3 A"),
    r("solenoid.current_max", -5.0, 5.0, "A", "default 1.5; proportional valves run 0-3 A"),
    // Spool valve.
    r("valve.spool_mass", 1e-3, 0.1, "kg", "default 8e-3; spools of 2-50 g"),
    r("valve.spring_rate", 2e3, 2e5, "N/m", "default 2e4"),
    r("valve.preload", -100.0, 100.0, "N", "default 10; below the solenoid's force"),
    r("valve.damping", 0.0, 200.0, "N s/m", "default 10 (ζ ≈ 0.4)"),
    r("valve.stroke", 5e-5, 5e-3, "m", "default 0.5e-3; spool strokes of 0.2-3 mm"),
    r("valve.fill_overlap", -5e-3, 5e-3, "m", "default 0.1e-3; inside the stroke"),
    r("valve.dump_overlap", -5e-3, 5e-3, "m", "default -0.1e-3; inside the stroke"),
    r("valve.area_gradient", 4e-4, 4e-2, "m", "default 4e-3; port widths of 1-30 mm"),
    r("valve.port_area_max", 2e-7, 2e-5, "m²", "default 2e-6; ports of 0.5-5 mm bore"),
    r("valve.discharge_coefficient", 1e-3, 1.0, "-", "default 0.65; an orifice passes at most its ideal flow"),
    r("valve.flow_force_coefficient", 0.0, 2.0, "-", "default 0.466 = 2·C_d·cos 69°, at most 2"),
    r("valve.supply_pressure", 1e5, 5e7, "Pa", "default 45e5; AMT units run 40-55 bar, hydraulics at most 500 bar"),
    r("valve.tank_pressure", -1e5, 1e6, "Pa", "default 0 (gauge); not below vacuum"),
    r("valve.laminar_pressure", 1e2, 1e6, "Pa", "default 1e4; below every pressure drop of interest"),
    // Fluid.
    r("fluid.temperature", -40.0, 150.0, "°C", "a transmission between a cold start and overheating"),
    r("fluid.density", 600.0, 1200.0, "kg/m³", "default 860; mineral oils 820-900, water glycol 1070"),
    r("fluid.kinematic_viscosity", 1e-6, 1e-3, "m²/s", "default 1e-5 (10 cSt); ISO VG 2-680 at 40 °C"),
    r("fluid.kinematic_viscosity_100", 0.5e-6, 1e-4, "m²/s", "default 2.7e-6; the Walther law needs > 0.3 cSt"),
    r("fluid.line_bulk_modulus", 1e7, 2.5e9, "Pa", "default 0.8e9; hoses soften it, oil alone is ≤ 2 GPa"),
    r("fluid.chamber_bulk_modulus", 1e7, 2.5e9, "Pa", "default 1e9; mineral oil ≤ 2 GPa"),
    r("fluid.bulk_modulus_temperature_coefficient", 0.0, 0.02, "1/K", "mineral oils: ≈ 0.005"),
    // Line.
    r("line.length", 0.05, 10.0, "m", "default 1; clutch lines of 0.2-3 m"),
    r("line.inner_radius", 2e-4, 2e-2, "m", "default 2e-3"),
    r("line.modes", 1.0, crate::parts::line::MAX_LINE_MODES as f64, "-", "default 6; the modal line model holds at most 8 modes"),
    // Actuator.
    r("actuator.piston_area", 7e-5, 7e-3, "m²", "default 7e-4 (30 mm bore)"),
    r("actuator.dead_volume", 1e-7, 1e-3, "m³", "default 1e-5"),
    r("actuator.bearing_mass", 0.05, 5.0, "kg", "default 0.5"),
    r("actuator.bearing_damping", 0.0, 1e4, "N s/m", "default 100"),
    r("actuator.bearing_travel", 1e-3, 0.05, "m", "default 9e-3; release travels of 5-15 mm"),
    r("actuator.belleville_engage.x[]", -0.01, 0.05, "m", "bearing positions: travels of at most 50 mm"),
    r("actuator.belleville_engage.y[]", -1e4, 1e5, "N", "default peak 2.2 kN; diaphragm springs of 1-20 kN"),
    r("actuator.belleville_disengage.x[]", -0.01, 0.05, "m", "bearing positions: travels of at most 50 mm"),
    r("actuator.belleville_disengage.y[]", -1e4, 1e5, "N", "default peak 1.9 kN; diaphragm springs of 1-20 kN"),
    r("actuator.lever_ratio", 0.5, 20.0, "-", "default 4; diaphragm levers of 3-5"),
    // Pressure plate.
    r("plate.mass", 0.3, 30.0, "kg", "default 3"),
    r("plate.damping", 0.0, 1e5, "N s/m", "default 1000"),
    r("plate.lift_stop", 2e-4, 2e-2, "m", "default 2e-3"),
    r("plate.cushion.x[]", -0.01, 0.05, "m", "plate lifts: at most a few mm"),
    r("plate.cushion.y[]", -1e4, 1e5, "N", "default 4.5-5.5 kN; clamp loads of 2-30 kN"),
    r("plate.lining_stiffness", 2e5, 2e9, "N/m", "default 2e7"),
    r("plate.kiss_travel", 5e-5, 5e-3, "m", "default 0.7e-3"),
    r("plate.contact_damping", 0.0, 1e6, "N s/m", "ζ ≈ 0.5 at k_1 is ≈ 8e3"),
    r("plate.kiss_point_offset", -0.5e-3, 0.5e-3, "m", "wear moves the kiss point by ≈ ±0.3 mm"),
    // Friction.
    r("friction.radius", 0.02, 1.0, "m", "default 0.18 (both faces); clutch discs of 180-430 mm"),
    r("friction.coefficients[0]", 0.05, 1.0, "-", "default 0.28; dry linings: μ of 0.2-0.5"),
    r("friction.coefficients[1]", -0.1, 0.1, "s/m", "default 8e-3"),
    r("friction.coefficients[2]", -0.01, 0.01, "s²/m²", "default -2.4e-4"),
    r("friction.coefficients[3]", -1e-3, 1e-3, "s³/m³", "default 2.5e-6"),
    r("friction.stick_speed", 0.01, 10.0, "rad/s", "default 1"),
    r("friction.scale", 0.1, 3.0, "-", "default 1; randomised 0.6-1.15"),
    r("friction.max_sliding_speed", 1.0, 200.0, "m/s", "default 40"),
    r("friction.slope", -0.02, 0.02, "1/(m/s)", "glazed linings: -0.002 … 0"),
    r("friction.fade_temperature", 50.0, 600.0, "°C", "organic linings: ≈ 200"),
    r("friction.fade_rate", 0.0, 0.01, "1/K", "organic linings: ≈ 0.001"),
    // Lining heat.
    r("thermal.surface_capacity", 1.0, 1e5, "J/K", "≈ 300 J/K"),
    r("thermal.body_capacity", 10.0, 1e6, "J/K", "≈ 4000 J/K"),
    r("thermal.conductance", 0.0, 1e4, "W/K", "≈ 40 W/K"),
    r("thermal.convection", 0.0, 1e4, "W/K", "≈ 10 W/K"),
    r("thermal.housing_temperature", -40.0, 150.0, "°C", "≈ 60 °C"),
    r("thermal.initial_temperature", -40.0, 600.0, "°C", "≈ 60 °C"),
    // Driveline and vehicle.
    r("driveline.engine_inertia", 0.02, 1e3, "kg m²", "default 0.2; up to a dynamometer's 1000 kg m²"),
    r("driveline.disc_inertia", 1e-3, 1.0, "kg m²", "default 0.01"),
    r("driveline.gearbox_inertia", 1e-3, 1.0, "kg m²", "default 0.02"),
    r("driveline.gearbox_damping", 0.0, 10.0, "N m s/rad", "default 0.01"),
    r("driveline.main_shaft_stiffness", 100.0, 1e6, "N m/rad", "default 2000"),
    r("driveline.main_shaft_damping", 0.0, 1e4, "N m s/rad", "default 35"),
    r("driveline.drive_shaft_stiffness", 1e3, 1e7, "N m/rad", "default 15e3"),
    r("driveline.drive_shaft_damping", 0.0, 1e4, "N m s/rad", "default 50"),
    r("driveline.gear_ratios[]", 0.2, 20.0, "-", "default 3.9 … 0.8; truck crawler gears ≤ 15"),
    r("driveline.final_drive", 1.0, 15.0, "-", "default 4"),
    r("driveline.wheel_inertia", 0.0, 100.0, "kg m²", "default 4"),
    r("driveline.tyre_radius", 0.1, 1.0, "m", "default 0.30"),
    r("driveline.vehicle_mass", 100.0, 1e5, "kg", "default 1300; up to a 60 t truck and trailer"),
    r("driveline.rolling_coefficient", 0.0, 0.1, "-", "default 0.012; tyres on asphalt 0.007-0.015"),
    r("driveline.drag_area", 0.0, 20.0, "m²", "default 0.65; trucks ≈ 6"),
    r("driveline.air_density", 0.0, 2.0, "kg/m³", "default 1.2; 1.5 at -40 °C"),
    r("driveline.grade", -0.5, 0.5, "rad", "default 0; roads are steeper than 30 % only off-road"),
    // Engine.
    r("engine.full_load.x[]", 0.0, 2000.0, "rad/s", "engine speeds: at most 19 000 rpm"),
    r("engine.full_load.y[]", 0.0, 5000.0, "N m", "torques must be ≥ 0; default peak 180, trucks ≤ 3500"),
    r("engine.drag_constant", 0.0, 200.0, "N m", "default 10"),
    r("engine.drag_slope", 0.0, 1.0, "N m s/rad", "default 0.02"),
    r("engine.rise_time_constant", 1e-3, 2.0, "s", "default 0.15 (manifold filling)"),
    r("engine.fall_time_constant", 1e-3, 1.0, "s", "default 0.02 (spark retard)"),
    r("engine.limiter_cut_speed", 50.0, 2000.0, "rad/s", "default 680 (6500 rpm)"),
    r("engine.limiter_restore_speed", 50.0, 2000.0, "rad/s", "default 660"),
    r("engine.idle_speed", 20.0, 300.0, "rad/s", "default 84 (800 rpm)"),
    r("engine.idle_gain", 0.0, 50.0, "N m s/rad", "default 1.2"),
    r("engine.idle_integral_gain", 0.0, 200.0, "N m/rad", "default 4"),
    r("engine.idle_torque_max", 0.0, 1000.0, "N m", "default 60"),
    r("engine.stall_speed", 0.0, 300.0, "rad/s", "default 50"),
    // TCU.
    r("tcu.cut_torque", -1000.0, 1000.0, "N m", "default -30"),
    r("tcu.sync_torque", -1000.0, 1000.0, "N m", "default -30"),
    r("tcu.lock_slip", 1e-3, 50.0, "rad/s", "default 1"),
    r("tcu.lock_hold", 0.0, 2.0, "s", "default 0.05"),
    r("tcu.restore_time", 0.0, 5.0, "s", "default 0.25 (0.2-0.3 s)"),
    // Scenario.
    r("scenario.gear", 1.0, 16.0, "-", "default 2; gearboxes have at most 16 gears"),
    r("scenario.engine_torque", -1000.0, 2000.0, "N m", "default 100; cars 50-400, trucks ≤ 2000"),
    r("scenario.engine_speed", 1.0, 2000.0, "rad/s", "default 450 (4300 rpm)"),
    r("scenario.slip_speed", -2000.0, 2000.0, "rad/s", "default 165; within the engine's speeds"),
    r("scenario.vehicle_speed", 0.0, 100.0, "m/s", "default 15; 360 km/h at most"),
    r("scenario.demand", 0.0, 1.0, "-", "a pedal position"),
    r("scenario.demand_rise_time", 0.0, 10.0, "s", "default 0; the launch uses 0.2"),
    // Numerics.
    r("numerics.max_substep", 1e-7, 1e-3, "s", "default 2.5e-5; converged below 5e-5"),
    r("numerics.max_driveline_substep", 1e-7, 1e-3, "s", "default 5e-5; 1e-4 converges, 2e-4 does not"),
    r("numerics.settle_tolerance", 0.0, 1e-6, "-", "default 1e-9; 0 = never hold the chain"),
];

/// The row of `path`: an exact match (`a.b`, `a.b[2]`) first, else the row of every entry of
/// the list (`a.b[]` for `a.b[2]`).
pub fn range_of(path: &str) -> Option<&'static Range> {
    row(path, &generic_path(path))
}

/// The rows of one generic path (`a.b[]`): the row of every entry and those of single entries.
#[derive(Default)]
struct Rows {
    any: Option<&'static Range>,
    single: Vec<&'static Range>,
}

/// FNV-1a: the table's keys are short and fixed, and the check hashes one per leaf at every
/// validation (SipHash made it the cost of the whole validation).
#[derive(Default)]
struct Fnv(u64);

impl std::hash::Hasher for Fnv {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        let mut h = if self.0 == 0 {
            0xcbf2_9ce4_8422_2325
        } else {
            self.0
        };
        for &b in bytes {
            h = (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3);
        }
        self.0 = h;
    }
}

/// The row of the leaf at `exact` (`a.b[2]`), whose path with `[]` for indices is `generic`.
fn row(exact: &str, generic: &str) -> Option<&'static Range> {
    type Index = HashMap<String, Rows, std::hash::BuildHasherDefault<Fnv>>;
    static INDEX: OnceLock<Index> = OnceLock::new();
    let index = INDEX.get_or_init(|| {
        let mut index = Index::default();
        for r in RANGES {
            let rows = index.entry(generic_path(r.path)).or_default();
            if r.path.ends_with("[]") || !r.path.contains('[') {
                rows.any = Some(r);
            } else {
                rows.single.push(r);
            }
        }
        index
    });
    let rows = index.get(generic)?;
    rows.single
        .iter()
        .find(|r| r.path == exact)
        .copied()
        .or(rows.any)
}

/// `path` with every list index replaced by `[]`.
fn generic_path(path: &str) -> String {
    let mut out = String::with_capacity(path.len());
    let mut in_index = false;
    for c in path.chars() {
        match c {
            '[' => {
                in_index = true;
                out.push_str("[]");
            }
            ']' => in_index = false,
            _ if in_index => {}
            _ => out.push(c),
        }
    }
    out
}

impl Range {
    /// Whether `value` lies in the range.
    pub fn contains(&self, value: f64) -> bool {
        (self.lo..=self.hi).contains(&value)
    }

    /// The reason of an out-of-range value: the range, its unit and where it comes from.
    pub fn reason(&self) -> String {
        let unit = if self.unit == "-" {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        format!(
            "must lie in [{}, {}]{unit} ({})",
            self.lo, self.hi, self.why
        )
    }
}

/// Every numeric leaf of `params` with its dotted path (list entries as `name[i]`).
pub fn numeric_leaves(params: &impl Serialize) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    for_each_leaf(params, |path, _, x| out.push((path.to_string(), x)));
    out
}

/// Calls `f` with the dotted path (`a.b[2]`), the path with `[]` for list indices (`a.b[]`)
/// and the value of every finite numeric leaf of `params`, as
/// serde sees them (names, flags and non-finite numbers are skipped: `validate` reports the
/// latter as not finite). A serializer that builds only the path, not a JSON tree: the check
/// runs at every validation, thousands of times when randomisation ranges are checked.
pub fn for_each_leaf(params: &impl Serialize, f: impl FnMut(&str, &str, f64)) {
    let mut walker = leaves::Walker {
        path: String::with_capacity(64),
        generic: String::with_capacity(64),
        f,
    };
    serde::Serialize::serialize(params, &mut walker).expect("parameters serialise");
}

mod leaves {
    use serde::ser::{self, Serialize};
    use std::fmt;

    /// Never produced by a walk of the parameters (they hold no map).
    #[derive(Debug)]
    pub struct Never;

    impl fmt::Display for Never {
        fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("the parameters hold a map")
        }
    }

    impl std::error::Error for Never {}

    impl ser::Error for Never {
        fn custom<T: fmt::Display>(_: T) -> Self {
            Never
        }
    }

    pub struct Walker<F> {
        pub path: String,
        pub generic: String,
        pub f: F,
    }

    impl<F: FnMut(&str, &str, f64)> Walker<F> {
        fn leaf(&mut self, x: f64) -> Result<(), Never> {
            if x.is_finite() {
                (self.f)(&self.path, &self.generic, x);
            }
            Ok(())
        }

        fn nested<T: Serialize + ?Sized>(&mut self, name: &str, value: &T) -> Result<(), Never> {
            let (len, generic) = (self.path.len(), self.generic.len());
            if len > 0 {
                self.path.push('.');
                self.generic.push('.');
            }
            self.path.push_str(name);
            self.generic.push_str(name);
            value.serialize(&mut *self)?;
            self.path.truncate(len);
            self.generic.truncate(generic);
            Ok(())
        }
    }

    /// The walker inside a list: the index of the next entry.
    pub struct Seq<'a, F> {
        walker: &'a mut Walker<F>,
        index: usize,
    }

    impl<F: FnMut(&str, &str, f64)> Seq<'_, F> {
        fn entry<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Never> {
            use std::fmt::Write;
            let w = &mut *self.walker;
            let (len, generic) = (w.path.len(), w.generic.len());
            let _ = write!(w.path, "[{}]", self.index);
            w.generic.push_str("[]");
            self.index += 1;
            value.serialize(&mut *w)?;
            w.path.truncate(len);
            w.generic.truncate(generic);
            Ok(())
        }
    }

    macro_rules! numbers {
        ($($method:ident: $t:ty),*) => {
            $(fn $method(self, v: $t) -> Result<(), Never> { self.leaf(v as f64) })*
        };
    }

    macro_rules! ignored {
        ($($method:ident($($t:ty),*)),*) => {
            $(fn $method(self, $(_: $t),*) -> Result<(), Never> { Ok(()) })*
        };
    }

    impl<'a, F: FnMut(&str, &str, f64)> ser::Serializer for &'a mut Walker<F> {
        type Ok = ();
        type Error = Never;
        type SerializeSeq = Seq<'a, F>;
        type SerializeTuple = Seq<'a, F>;
        type SerializeTupleStruct = Seq<'a, F>;
        type SerializeTupleVariant = Seq<'a, F>;
        type SerializeMap = ser::Impossible<(), Never>;
        type SerializeStruct = Self;
        type SerializeStructVariant = Self;

        numbers!(serialize_i8: i8, serialize_i16: i16, serialize_i32: i32, serialize_i64: i64,
            serialize_u8: u8, serialize_u16: u16, serialize_u32: u32, serialize_u64: u64,
            serialize_f32: f32, serialize_f64: f64);
        ignored!(
            serialize_bool(bool),
            serialize_char(char),
            serialize_str(&str),
            serialize_bytes(&[u8]),
            serialize_none(),
            serialize_unit(),
            serialize_unit_struct(&'static str),
            serialize_unit_variant(&'static str, u32, &'static str)
        );

        fn serialize_some<T: Serialize + ?Sized>(self, v: &T) -> Result<(), Never> {
            v.serialize(self)
        }
        fn serialize_newtype_struct<T: Serialize + ?Sized>(
            self,
            _: &'static str,
            v: &T,
        ) -> Result<(), Never> {
            v.serialize(self)
        }
        fn serialize_newtype_variant<T: Serialize + ?Sized>(
            self,
            _: &'static str,
            _: u32,
            variant: &'static str,
            v: &T,
        ) -> Result<(), Never> {
            self.nested(variant, v)
        }
        fn serialize_seq(self, _: Option<usize>) -> Result<Seq<'a, F>, Never> {
            Ok(Seq {
                walker: self,
                index: 0,
            })
        }
        fn serialize_tuple(self, _: usize) -> Result<Seq<'a, F>, Never> {
            self.serialize_seq(None)
        }
        fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Seq<'a, F>, Never> {
            self.serialize_seq(None)
        }
        fn serialize_tuple_variant(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            _: usize,
        ) -> Result<Seq<'a, F>, Never> {
            self.serialize_seq(None)
        }
        fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, Never> {
            Err(Never)
        }
        fn serialize_struct(self, _: &'static str, _: usize) -> Result<Self, Never> {
            Ok(self)
        }
        fn serialize_struct_variant(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            _: usize,
        ) -> Result<Self, Never> {
            Ok(self)
        }
    }

    macro_rules! structs {
        ($($tr:ident),*) => {$(
            impl<F: FnMut(&str, &str, f64)> ser::$tr for &mut Walker<F> {
                type Ok = ();
                type Error = Never;
                fn serialize_field<T: Serialize + ?Sized>(
                    &mut self,
                    key: &'static str,
                    v: &T,
                ) -> Result<(), Never> {
                    self.nested(key, v)
                }
                fn end(self) -> Result<(), Never> {
                    Ok(())
                }
            }
        )*};
    }

    structs!(SerializeStruct, SerializeStructVariant);

    macro_rules! seqs {
        ($($tr:ident :: $method:ident),*) => {$(
            impl<F: FnMut(&str, &str, f64)> ser::$tr for Seq<'_, F> {
                type Ok = ();
                type Error = Never;
                fn $method<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Never> {
                    self.entry(v)
                }
                fn end(self) -> Result<(), Never> {
                    Ok(())
                }
            }
        )*};
    }

    seqs!(
        SerializeSeq::serialize_element,
        SerializeTuple::serialize_element,
        SerializeTupleStruct::serialize_field,
        SerializeTupleVariant::serialize_field
    );
}

/// Records every numeric field of `params` outside its plausible range in `v` (whose scope
/// must be the parameters' root), skipping the fields `v` has already failed.
pub(crate) fn check(params: &impl Serialize, v: &mut Validator) {
    for_each_leaf(params, |path, generic, value| match row(path, generic) {
        Some(range) if range.contains(value) => {}
        _ if v.failed(path) => {}
        Some(range) => v.fail(path, show(value), range.reason()),
        // A field without a row: the tests below catch it before it ships.
        None => v.fail(
            path,
            value,
            "has no plausible range (env-core/src/scenario/plausible.rs)",
        ),
    });
}

/// Records in `v` a randomisation range `[lo, hi]` of option `name` that sets the parameter
/// at `path` outside that parameter's plausible range (`lo`, `hi` already in its unit).
pub(crate) fn check_range(v: &mut Validator, name: &str, [lo, hi]: [f64; 2], path: &str) {
    let range = range_of(path).expect("a parameter of the table");
    if !(range.contains(lo) && range.contains(hi)) {
        v.fail(
            name,
            format!("[{lo}, {hi}]"),
            format!("sets {path}, which {}", range.reason()),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::params::Params;
    use crate::scenario::task::Task;

    fn presets() -> Vec<Params> {
        let mut all = vec![Params::default()];
        all.extend(
            [
                Task::Engagement,
                Task::Upshift,
                Task::Downshift,
                Task::Launch,
            ]
            .map(Params::for_task),
        );
        all
    }

    /// Adding a parameter without a row (or a preset outside it) fails here.
    #[test]
    fn every_numeric_field_of_every_preset_has_a_range_and_lies_inside_it() {
        for p in presets() {
            let leaves = numeric_leaves(&p);
            assert!(leaves.len() > 100, "{}", leaves.len());
            for (path, value) in leaves {
                let range = range_of(&path).unwrap_or_else(|| panic!("no range for {path}"));
                assert!(
                    range.contains(value),
                    "{path} = {value}: {}",
                    range.reason()
                );
                assert!(range.lo < range.hi && !range.why.is_empty(), "{path}");
            }
        }
    }

    /// Every row names a field that exists (no stale rows).
    #[test]
    fn every_row_names_a_field() {
        let paths: Vec<String> = numeric_leaves(&Params::default())
            .into_iter()
            .flat_map(|(p, _)| [generic_path(&p), p])
            .collect();
        for row in RANGES {
            assert!(
                paths.iter().any(|p| p == row.path),
                "stale row {}",
                row.path
            );
        }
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
    fn list_entries_use_the_indexed_row_first() {
        assert_eq!(range_of("friction.coefficients[2]").unwrap().unit, "s²/m²");
        assert_eq!(
            range_of("driveline.gear_ratios[7]").unwrap().path,
            "driveline.gear_ratios[]"
        );
        assert!(range_of("valve.spool_mas").is_none());
        assert_eq!(generic_path("a.b[12].c[3]"), "a.b[].c[]");
    }
}
