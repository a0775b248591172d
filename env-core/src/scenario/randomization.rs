//! Domain randomisation: documented ranges, drawn uniformly with a seeded generator.
//!
//! Each range is `[lo, hi]` (uniform; `lo = hi` fixes the value); an absent range leaves the
//! base parameter as it is. [`Randomization::nominal`] gives the ranges used for the
//! randomised evaluation set:
//!
//! | field | range | what it changes |
//! |---|---|---|
//! | `oil_temperature` \[°C\] | −20 … 100 | `fluid.temperature`: the viscosity by the Walther law through the base's 40 and 100 °C points (VG 10: 197 cSt at −20 °C, 20× the 40 °C value; 2.7 cSt at 100 °C) and both bulk moduli `β = β_40·exp(−k_β·(T − 40))` ([`crate::parts::fluid::FluidParams`]) |
//! | `friction_scale` \[-\] | 0.85 … 1.15 | multiplier on `μ` (lining wear, temperature) |
//! | `clamp_spring_scale` \[-\] | 0.92 … 1.08 | multiplier on the cushion spring `f_cu` |
//! | `engine_torque` \[N m\] | 50 … 150 | `T_e` |
//! | `slip_speed` \[rad/s\] | 150 … 180 | initial slip after the shift |
//! | `vehicle_mass` \[kg\] | 1100 … 1700 | `m` (and so `J_w`) |
//! | `gears` | 2, 3, 4 | engaged gear, uniform over the list (the gear after an upshift) |
//! | `downshift_probability` | 0.25 | chance that the shift was a downshift: the slip is negative (disc faster than the engine) |
//! | `friction_slope` \[1/(m/s)\] | −0.002 … 0 | `friction.slope`, `dμ/dv` of a glazed or contaminated lining (0: a sound one) |
//! | `kiss_point_offset` \[m\] | −0.3e-3 … 0.3e-3 | `plate.kiss_point_offset`, lining wear (unknown to the baselines) |
//!
//! The tasks ([`Randomization::for_task`]) add, after the fields above:
//!
//! | field | range (upshift / downshift / launch) | what it changes |
//! |---|---|---|
//! | `shift_engine_speed` \[rad/s\] | 300 … 600 / 150 … 330 / – | engine speed before the shift, from which the vehicle speed follows: `v = ω·r_w/(i_from·i_f)` |
//! | `demand` \[-\] | 0.3 … 1 / 0.3 … 1 / 0.5 … 1 | driver's pedal position |
//! | `grade` \[-\] | – / – / 0 … 0.06 | road grade, rise over run (a hill start); `α = atan(grade)` |
//! | `coasting_probability` | – / 0.3 / – | chance that the driver is off the pedal (demand 0: a coasting downshift) |
//!
//! and each task draws its gears from its own list (upshift into 2-4, downshift into 2-3,
//! launch in 1), with the nominal oil, friction, clamp-spring and mass ranges.
//!
//! The draws happen in the order `oil_temperature` … `grade` (the tables' order, with the
//! lining's `friction_slope` last), one uniform number per present range, so a given seed and
//! index always give the same plant (and absent ranges draw nothing).

use super::params::Params;
use super::task::{Start, Task};
use crate::error::{Result, Validator};
use crate::rng::EnvRng;
use rand::Rng;
use serde::{Deserialize, Serialize};

pub use crate::parts::fluid::REFERENCE_TEMPERATURE;

/// Most entries of [`Randomization::gears`]: every gear is validated at every corner of the
/// ranges, so the list bounds that work (a gearbox has at most 16 gears; repeats weight them).
pub const MAX_GEARS: usize = 64;

/// Ranges to randomise over; `None` keeps the base value.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Randomization {
    /// Oil temperature \[°C\] (`fluid.temperature`): viscosity and bulk moduli.
    pub oil_temperature: Option<[f64; 2]>,
    /// Multiplier on the friction coefficient \[-\].
    pub friction_scale: Option<[f64; 2]>,
    /// Multiplier on the cushion (clamp) spring \[-\].
    pub clamp_spring_scale: Option<[f64; 2]>,
    /// Engine torque \[N m\].
    pub engine_torque: Option<[f64; 2]>,
    /// Initial slip speed \[rad/s\].
    pub slip_speed: Option<[f64; 2]>,
    /// Vehicle mass \[kg\].
    pub vehicle_mass: Option<[f64; 2]>,
    /// Gears to draw the engaged gear from (1-based), uniformly.
    pub gears: Option<Vec<usize>>,
    /// Probability that the shift was a downshift (negative slip), in \[0, 1\] (the
    /// `engagement` task only).
    pub downshift_probability: Option<f64>,
    /// Engine speed before the shift \[rad/s\] (`upshift`, `downshift`): sets the vehicle speed.
    pub shift_engine_speed: Option<[f64; 2]>,
    /// Driver's pedal position \[-\].
    pub demand: Option<[f64; 2]>,
    /// Road grade, rise over run \[-\].
    pub grade: Option<[f64; 2]>,
    /// Probability that the driver is off the pedal (demand 0), in \[0, 1\].
    pub coasting_probability: Option<f64>,
    /// Slope `dμ/dv` of the lining \[1/(m/s)\] (`friction.slope`).
    pub friction_slope: Option<[f64; 2]>,
    /// Kiss-point offset from wear \[m\] (`plate.kiss_point_offset`).
    pub kiss_point_offset: Option<[f64; 2]>,
}

impl Randomization {
    /// The documented nominal ranges (module docs).
    pub fn nominal() -> Self {
        Self {
            oil_temperature: Some([-20.0, 100.0]),
            friction_scale: Some([0.85, 1.15]),
            clamp_spring_scale: Some([0.92, 1.08]),
            engine_torque: Some([50.0, 150.0]),
            slip_speed: Some([150.0, 180.0]),
            vehicle_mass: Some([1100.0, 1700.0]),
            gears: Some(vec![2, 3, 4]),
            downshift_probability: Some(0.25),
            friction_slope: Some([-0.002, 0.0]),
            kiss_point_offset: Some([-0.3e-3, 0.3e-3]),
            ..Self::default()
        }
    }

    /// The documented ranges of a task (module docs): the nominal ranges of the plant (oil,
    /// friction, clamp spring, mass, lining, kiss point) and the task's own ([`Task::preset`])
    /// in place of the engagement's scenario ranges; a task without its own gives
    /// [`Randomization::nominal`].
    pub fn for_task(task: Task) -> Self {
        let Some(own) = task.preset().ranges else {
            return Self::nominal();
        };
        Self {
            engine_torque: None,
            slip_speed: None,
            downshift_probability: None,
            gears: Some(own.gears.to_vec()),
            shift_engine_speed: own.shift_engine_speed,
            demand: own.demand,
            grade: own.grade,
            coasting_probability: own.coasting_probability,
            ..Self::nominal()
        }
    }

    fn ranges(&self) -> [(&'static str, Option<[f64; 2]>); 11] {
        [
            ("oil_temperature", self.oil_temperature),
            ("friction_scale", self.friction_scale),
            ("clamp_spring_scale", self.clamp_spring_scale),
            ("engine_torque", self.engine_torque),
            ("slip_speed", self.slip_speed),
            ("vehicle_mass", self.vehicle_mass),
            ("shift_engine_speed", self.shift_engine_speed),
            ("demand", self.demand),
            ("grade", self.grade),
            ("friction_slope", self.friction_slope),
            ("kiss_point_offset", self.kiss_point_offset),
        ]
    }

    /// Checks the ranges and that every corner of them gives valid parameters around `base`
    /// (so that drawing can never fail later).
    pub fn validate_against(&self, base: &Params) -> Result<()> {
        self.validate()?;
        let ranges = self.ranges();
        let present: Vec<usize> = (0..ranges.len())
            .filter(|&k| ranges[k].1.is_some())
            .collect();
        let mut gears = self
            .gears
            .clone()
            .unwrap_or_else(|| vec![base.scenario.gear]);
        // Repeats weight a gear's draws; one check each.
        gears.sort_unstable();
        gears.dedup();
        for corner in 0..(1u32 << present.len()) {
            let pick: Vec<f64> = present
                .iter()
                .enumerate()
                .map(|(b, &k)| ranges[k].1.expect("present")[((corner >> b) & 1) as usize])
                .collect();
            for &gear in &gears {
                for (down, coast) in [(false, false), (true, false), (false, true)] {
                    let mut it = pick.iter().copied();
                    let mut fixed = |r: Option<[f64; 2]>| r.and_then(|_| it.next());
                    let p = self.apply(base, &mut fixed, gear, down, coast);
                    p.validate()?;
                }
            }
        }
        Ok(())
    }

    /// Checks every range: finite, `lo ≤ hi`, and inside physical limits.
    pub fn validate(&self) -> Result<()> {
        let mut v = Validator::new();
        v.scope("randomization", |v| {
            for (name, range) in self.ranges() {
                let Some([lo, hi]) = range else { continue };
                if !(lo.is_finite() && hi.is_finite()) {
                    v.fail(name, format!("[{lo}, {hi}]"), "bounds must be finite");
                } else if lo > hi {
                    v.fail(
                        name,
                        format!("[{lo}, {hi}]"),
                        "lower bound exceeds upper bound",
                    );
                }
            }
            // The ranges that set a parameter: inside its plausible range (declared with it).
            for (name, range, path) in [
                ("oil_temperature", self.oil_temperature, "fluid.temperature"),
                (
                    "engine_torque",
                    self.engine_torque,
                    "scenario.engine_torque",
                ),
                ("slip_speed", self.slip_speed, "scenario.slip_speed"),
                ("vehicle_mass", self.vehicle_mass, "driveline.vehicle_mass"),
                ("demand", self.demand, "scenario.demand"),
                // Drawn as rise over run, stored as an angle.
                (
                    "grade",
                    self.grade.map(|g| g.map(f64::atan)),
                    "driveline.grade",
                ),
                ("friction_slope", self.friction_slope, "friction.slope"),
                (
                    "kiss_point_offset",
                    self.kiss_point_offset,
                    "plate.kiss_point_offset",
                ),
            ] {
                let Some([lo, hi]) = range.filter(|r| r.iter().all(|x| x.is_finite())) else {
                    continue;
                };
                let plausible = Params::range_of(path).expect("a declared parameter");
                if !(plausible.contains(lo) && plausible.contains(hi)) {
                    v.fail(
                        name,
                        format!("[{lo}, {hi}]"),
                        format!("sets {path}, which {}", plausible.reason()),
                    );
                }
            }
            for (name, r) in [
                ("friction_scale", self.friction_scale),
                ("clamp_spring_scale", self.clamp_spring_scale),
                ("vehicle_mass", self.vehicle_mass),
            ] {
                if let Some([lo, _]) = r {
                    if lo <= 0.0 {
                        v.fail(name, lo, "lower bound must be > 0");
                    }
                }
            }
            if let Some(g) = &self.gears {
                if g.is_empty() {
                    v.fail("gears", "[]", "needs at least one gear");
                } else if g.len() > MAX_GEARS {
                    v.fail(
                        "gears",
                        format!("{} entries", g.len()),
                        format!("at most {MAX_GEARS} (each is validated at every corner)"),
                    );
                }
            }
            if let Some(p) = self.downshift_probability {
                v.within("downshift_probability", p, 0.0, 1.0);
            }
            if let Some(p) = self.coasting_probability {
                v.within("coasting_probability", p, 0.0, 1.0);
            }
            if let Some([lo, hi]) = self.shift_engine_speed {
                if lo <= 0.0 {
                    v.fail("shift_engine_speed", lo, "lower bound must be > 0");
                }
                if hi > 1000.0 {
                    v.fail("shift_engine_speed", hi, "upper bound must be ≤ 1000 rad/s");
                }
            }
        });
        v.finish()
    }

    /// A plant drawn from the ranges around `base`, validated.
    pub fn sample(&self, base: &Params, rng: &mut EnvRng) -> Result<Params> {
        self.validate()?;
        let p = self.draw(base, rng);
        p.validate()?;
        Ok(p)
    }

    /// A plant drawn from the ranges around `base`, without validation: for callers that ran
    /// [`Randomization::validate_against`] on the same `base` (every draw is then valid).
    pub fn draw(&self, base: &Params, rng: &mut EnvRng) -> Params {
        let mut uniform = |r: Option<[f64; 2]>| r.map(|[lo, hi]| lo + (hi - lo) * rng.gen::<f64>());
        let mut values = Vec::with_capacity(11);
        for (_, r) in self.ranges() {
            values.push(uniform(r));
        }
        let gear = match &self.gears {
            Some(g) => g[rng.gen_range(0..g.len())],
            None => base.scenario.gear,
        };
        let down = self
            .downshift_probability
            .is_some_and(|p| rng.gen::<f64>() < p);
        let coast = self
            .coasting_probability
            .is_some_and(|p| rng.gen::<f64>() < p);
        let mut it = values.into_iter();
        let mut next = |_: Option<[f64; 2]>| it.next().flatten();
        self.apply(base, &mut next, gear, down, coast)
    }

    /// Applies drawn values (in table order, `None` for absent ranges) to `base`.
    fn apply(
        &self,
        base: &Params,
        value: &mut dyn FnMut(Option<[f64; 2]>) -> Option<f64>,
        gear: usize,
        downshift: bool,
        coasting: bool,
    ) -> Params {
        let mut p = base.clone();
        if let Some(temp) = value(self.oil_temperature) {
            p.fluid.temperature = temp;
        }
        if let Some(s) = value(self.friction_scale) {
            p.friction.scale *= s;
        }
        if let Some(s) = value(self.clamp_spring_scale) {
            p.plate.cushion = p.plate.cushion.scaled(s);
        }
        if let Some(t) = value(self.engine_torque) {
            p.scenario.engine_torque = t;
        }
        if let Some(w) = value(self.slip_speed) {
            p.scenario.slip_speed = w;
        }
        if let Some(m) = value(self.vehicle_mass) {
            p.driveline.vehicle_mass = m;
        }
        p.scenario.gear = gear;
        if downshift {
            p.scenario.slip_speed = -p.scenario.slip_speed.abs();
        }
        if let Some(w) = value(self.shift_engine_speed) {
            // The gear before the shift: one below (upshift) or above (downshift) the new one.
            let from = match p.scenario.task.preset().start {
                Start::Shift { from } => gear.checked_add_signed(from),
                Start::Given | Start::Standstill => None,
            };
            let d = &p.driveline;
            if let Some(r) = from
                .filter(|&g| g >= 1)
                .and_then(|g| d.gear_ratios.get(g - 1))
            {
                p.scenario.vehicle_speed = w * d.tyre_radius / (r * d.final_drive);
            }
        }
        if let Some(x) = value(self.demand) {
            p.scenario.demand = x;
        }
        if let Some(g) = value(self.grade) {
            p.driveline.grade = g.atan();
        }
        if coasting {
            p.scenario.demand = 0.0;
        }
        if let Some(x) = value(self.friction_slope) {
            p.friction.slope = x;
        }
        if let Some(x) = value(self.kiss_point_offset) {
            p.plate.kiss_point_offset = x;
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::env_rng;

    #[test]
    fn draws_inside_ranges_and_repeat() {
        let r = Randomization::nominal();
        let base = Params::default();
        let a = r.sample(&base, &mut env_rng(7, 3)).unwrap();
        let b = r.sample(&base, &mut env_rng(7, 3)).unwrap();
        assert_eq!(a, b);
        assert!((50.0..=150.0).contains(&a.scenario.engine_torque));
        assert!((1100.0..=1700.0).contains(&a.driveline.vehicle_mass));
        assert_ne!(a, r.sample(&base, &mut env_rng(7, 4)).unwrap());
    }

    #[test]
    fn nominal_ranges_are_valid_everywhere() {
        Randomization::nominal()
            .validate_against(&Params::default())
            .unwrap();
    }

    #[test]
    fn task_ranges_are_valid_everywhere() {
        for task in Task::ALL {
            Randomization::for_task(task)
                .validate_against(&Params::for_task(task))
                .unwrap();
        }
    }

    #[test]
    fn rejects_inverted_range() {
        let r = Randomization {
            engine_torque: Some([150.0, 50.0]),
            ..Default::default()
        };
        let e = r.validate().unwrap_err().to_string();
        assert!(
            e.contains("randomization.engine_torque") && e.contains("exceeds"),
            "{e}"
        );
    }
}
