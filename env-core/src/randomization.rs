//! Domain randomisation: documented ranges, drawn uniformly with a seeded generator.
//!
//! Each range is `[lo, hi]` (uniform; `lo = hi` fixes the value); an absent range leaves the
//! base parameter as it is. [`Randomization::nominal`] gives the ranges used for the
//! randomised evaluation set:
//!
//! | field | range | what it changes |
//! |---|---|---|
//! | `oil_temperature` [°C] | 20 … 90 | `ν = ν_ref·exp(−0.025·(T − 40))` (VG-class oil: ν falls ≈ 4.5× from 40 to 100 °C) and both bulk moduli `β = β_ref·(1 − 0.004·(T − 40))`; the base parameters are taken at 40 °C |
//! | `friction_scale` [-] | 0.85 … 1.15 | multiplier on `μ` (lining wear, temperature) |
//! | `clamp_spring_scale` [-] | 0.92 … 1.08 | multiplier on the cushion spring `f_cu` |
//! | `engine_torque` [N m] | 50 … 150 | `T_e` |
//! | `slip_speed` [rad/s] | 150 … 180 | initial slip after the shift |
//! | `vehicle_mass` [kg] | 1100 … 1700 | `m` (and so `J_w`) |
//!
//! The draws happen in the order of the table, one uniform number per present range, so a
//! given seed and index always give the same plant.

use crate::error::{Result, Validator};
use crate::params::Params;
use crate::rng::EnvRng;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Reference temperature of the base parameters [°C].
pub const REFERENCE_TEMPERATURE: f64 = 40.0;

/// Ranges to randomise over; `None` keeps the base value.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Randomization {
    /// Oil temperature [°C]: viscosity and bulk moduli.
    pub oil_temperature: Option<[f64; 2]>,
    /// Multiplier on the friction coefficient [-].
    pub friction_scale: Option<[f64; 2]>,
    /// Multiplier on the cushion (clamp) spring [-].
    pub clamp_spring_scale: Option<[f64; 2]>,
    /// Engine torque [N m].
    pub engine_torque: Option<[f64; 2]>,
    /// Initial slip speed [rad/s].
    pub slip_speed: Option<[f64; 2]>,
    /// Vehicle mass [kg].
    pub vehicle_mass: Option<[f64; 2]>,
}

impl Randomization {
    /// The documented nominal ranges (module docs).
    pub fn nominal() -> Self {
        Self {
            oil_temperature: Some([20.0, 90.0]),
            friction_scale: Some([0.85, 1.15]),
            clamp_spring_scale: Some([0.92, 1.08]),
            engine_torque: Some([50.0, 150.0]),
            slip_speed: Some([150.0, 180.0]),
            vehicle_mass: Some([1100.0, 1700.0]),
        }
    }

    fn ranges(&self) -> [(&'static str, Option<[f64; 2]>); 6] {
        [
            ("oil_temperature", self.oil_temperature),
            ("friction_scale", self.friction_scale),
            ("clamp_spring_scale", self.clamp_spring_scale),
            ("engine_torque", self.engine_torque),
            ("slip_speed", self.slip_speed),
            ("vehicle_mass", self.vehicle_mass),
        ]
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
            if let Some([lo, hi]) = self.oil_temperature {
                if lo < -40.0 || hi > 150.0 {
                    v.fail(
                        "oil_temperature",
                        format!("[{lo}, {hi}]"),
                        "must lie in [-40, 150] °C",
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
        });
        v.finish()
    }

    /// A plant drawn from the ranges around `base`, validated.
    pub fn sample(&self, base: &Params, rng: &mut EnvRng) -> Result<Params> {
        self.validate()?;
        let mut draw = |r: Option<[f64; 2]>| r.map(|[lo, hi]| lo + (hi - lo) * rng.gen::<f64>());
        let mut p = base.clone();
        if let Some(temp) = draw(self.oil_temperature) {
            let dt = temp - REFERENCE_TEMPERATURE;
            p.fluid.kinematic_viscosity *= (-0.025 * dt).exp();
            let beta = 1.0 - 0.004 * dt;
            p.fluid.line_bulk_modulus *= beta;
            p.fluid.chamber_bulk_modulus *= beta;
        }
        if let Some(s) = draw(self.friction_scale) {
            p.friction.scale *= s;
        }
        if let Some(s) = draw(self.clamp_spring_scale) {
            p.plate.cushion = p.plate.cushion.scaled(s);
        }
        if let Some(t) = draw(self.engine_torque) {
            p.scenario.engine_torque = t;
        }
        if let Some(w) = draw(self.slip_speed) {
            p.scenario.slip_speed = w;
        }
        if let Some(m) = draw(self.vehicle_mass) {
            p.driveline.vehicle_mass = m;
        }
        p.validate()?;
        Ok(p)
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
