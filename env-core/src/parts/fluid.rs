//! The hydraulic oil: density, viscosity by the Walther law and bulk moduli, taken at the
//! oil's temperature (docs/MODEL.md §6.4). Shared by the valve, the line and the chamber.

use crate::declare::{parameters, range};

/// Reference temperature of the oil's 40 °C properties \[°C\] (ISO 3448's grading point).
pub const REFERENCE_TEMPERATURE: f64 = 40.0;

/// Temperature of the oil's second viscosity point \[°C\] (ASTM D341 / ISO 2909).
pub const HOT_REFERENCE_TEMPERATURE: f64 = 100.0;

/// The Walther equation (ASTM D341): kinematic viscosity \[m²/s\] at `temperature` \[°C\] of
/// the oil through the two points `(T [°C], ν [m²/s])`, from
/// `log10(log10(ν_cSt + 0.7)) = A − B·log10(T_K)`.
pub fn walther(points: [(f64, f64); 2], temperature: f64) -> f64 {
    let w = |nu: f64| (nu * 1e6 + 0.7).log10().log10();
    let x = |celsius: f64| (celsius + 273.15).log10();
    let [(t1, nu1), (t2, nu2)] = points;
    let (w1, w2) = (w(nu1), w(nu2));
    let v = w1 + (w2 - w1) * (x(temperature) - x(t1)) / (x(t2) - x(t1));
    (10f64.powf(10f64.powf(v)) - 0.7) * 1e-6
}

parameters! {
    /// Hydraulic oil. The viscosity and the bulk moduli are given at 40 °C and taken at the oil's
    /// `temperature` ([`FluidParams::viscosity`], [`FluidParams::bulk_modulus_factor`]).
    pub struct FluidParams {
        /// Oil temperature \[°C\]. Default 40 (R: a warm transmission; the reference of the
        /// other fields, so that a file without it keeps its plant bit for bit).
        temperature: f64 = REFERENCE_TEMPERATURE, "R",
            range(-40.0, 150.0, "°C", "a transmission between a cold start and overheating");
        /// `ρ` \[kg/m³\], density. Default 860 (R: ATF/hydraulic oil at 40 °C).
        density: f64 = 860.0, "R",
            range(600.0, 1200.0, "kg/m³", "default 860; mineral oils 820-900, water glycol 1070");
        /// `ν_40` \[m²/s\], kinematic viscosity at 40 °C. Default 1.0e-5 (R: 10 cSt, ISO VG 10).
        kinematic_viscosity: f64 = 1.0e-5, "R",
            range(1e-6, 1e-3, "m²/s", "default 1e-5 (10 cSt); ISO VG 2-680 at 40 °C");
        /// `ν_100` \[m²/s\], kinematic viscosity at 100 °C, the second point of the Walther law.
        /// Default 2.7e-6 (R: 2.7 cSt, a VG 10-class mineral fluid of viscosity index ≈ 100).
        kinematic_viscosity_100: f64 = 2.7e-6, "R",
            range(0.5e-6, 1e-4, "m²/s", "default 2.7e-6; the Walther law needs > 0.3 cSt");
        /// `β_e` \[Pa\], effective bulk modulus in the line at 40 °C (hose compliance lowers it).
        /// Default 0.8e9 (R).
        line_bulk_modulus: f64 = 0.8e9, "R",
            range(1e7, 2.5e9, "Pa", "default 0.8e9; hoses soften it, oil alone is ≤ 2 GPa");
        /// `β` \[Pa\], bulk modulus in the chamber at 40 °C. Default 1.0e9 (R).
        chamber_bulk_modulus: f64 = 1.0e9, "R",
            range(1e7, 2.5e9, "Pa", "default 1e9; mineral oil ≤ 2 GPa");
        /// `k_β` \[1/K\], temperature coefficient of both bulk moduli:
        /// `β(T) = β_40·exp(−k_β·(T − 40 °C))`. Default 5e-3 (L: the logarithm of a mineral oil's
        /// bulk modulus falls linearly with temperature, ≈ 0.4-0.6 % per K, Klaus and O'Brien
        /// 1964; applied to the line's effective modulus as well, whose hose share is taken to
        /// soften alike).
        bulk_modulus_temperature_coefficient: f64 = 5e-3, "L",
            range(0.0, 0.02, "1/K", "mineral oils: ≈ 0.005");
    }
    relations(s, v) {
        if s.kinematic_viscosity_100 >= s.kinematic_viscosity {
            v.broken(
                "kinematic_viscosity_100",
                s.kinematic_viscosity_100,
                format!(
                    "must be below kinematic_viscosity = {} m²/s (oil thins when hot)",
                    s.kinematic_viscosity
                ),
            );
        }
    }
}

impl FluidParams {
    /// `ν(T)` \[m²/s\] at `temperature` \[°C\]: the Walther equation of ASTM D341,
    /// `log10(log10(ν_cSt + 0.7)) = A − B·log10(T_K)`, through `(40 °C, ν_40)` and
    /// `(100 °C, ν_100)`; exactly `ν_40` at 40 °C.
    pub fn viscosity_at(&self, temperature: f64) -> f64 {
        if temperature == REFERENCE_TEMPERATURE {
            return self.kinematic_viscosity;
        }
        walther(
            [
                (REFERENCE_TEMPERATURE, self.kinematic_viscosity),
                (HOT_REFERENCE_TEMPERATURE, self.kinematic_viscosity_100),
            ],
            temperature,
        )
    }

    /// `ν` \[m²/s\] at the oil's temperature.
    pub fn viscosity(&self) -> f64 {
        self.viscosity_at(self.temperature)
    }

    /// `β(T)/β_40` \[-\] at the oil's temperature.
    pub fn bulk_modulus_factor(&self) -> f64 {
        (-self.bulk_modulus_temperature_coefficient * (self.temperature - REFERENCE_TEMPERATURE))
            .exp()
    }

    /// `β_e` \[Pa\] of the line at the oil's temperature.
    pub fn line_bulk(&self) -> f64 {
        self.line_bulk_modulus * self.bulk_modulus_factor()
    }

    /// `β` \[Pa\] of the chamber at the oil's temperature.
    pub fn chamber_bulk(&self) -> f64 {
        self.chamber_bulk_modulus * self.bulk_modulus_factor()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn walther_law_through_the_reference_points() {
        let f = FluidParams::default();
        assert_eq!(f.viscosity_at(40.0), 10e-6);
        let hot = f.viscosity_at(100.0);
        assert!((hot / 2.7e-6 - 1.0).abs() < 1e-12, "{hot}");
        // Monotonic, and the cold-start magnitude of a VG 10 oil (≈ 20× at −20 °C).
        let cold = f.viscosity_at(-20.0);
        assert!(
            f.viscosity_at(0.0) < cold && (150e-6..250e-6).contains(&cold),
            "{cold}"
        );
    }

    /// The law against a tabulated third point: the lightest mineral oil of Stachowiak and
    /// Batchelor, Engineering Tribology (Table 2.3, "spindle oil"): 18.6, 6.3 and 2.4 mPa s
    /// at 30, 60 and 100 °C (ν_40 ≈ 14 cSt, the VG 10-15 class; density taken constant,
    /// 870 kg/m³). Through the 30 and 100 °C points, the 60 °C point within 10 %.
    #[test]
    fn walther_law_predicts_a_tabulated_third_point() {
        let nu = |mpa_s: f64| mpa_s * 1e-3 / 870.0;
        let predicted = walther([(30.0, nu(18.6)), (100.0, nu(2.4))], 60.0);
        let error = predicted / nu(6.3) - 1.0;
        println!(
            "spindle oil at 60 °C: {predicted:e} m²/s, {:.1} %",
            100.0 * error
        );
        assert!(error.abs() < 0.10, "{error}");
    }
}
