//! Lining heat (docs/MODEL.md §6.5): two thermal nodes fed by the clutch's dissipated energy.
//!
//! ```text
//! C_s·Ṫ_s = P − G·(T_s − T_b)                   friction surfaces (lining and the faces)
//! C_b·Ṫ_b = G·(T_s − T_b) − H·(T_b − T_h)       pressure plate and flywheel
//! ```
//! `P = T_c·ω_rel` is the power the driveline books as friction loss; the body node loses heat
//! by convection `H` to the bell housing at `T_h`.
//!
//! Scheme: once per control period `Δt`, with the period's dissipated energy `E = ∫P dt` (taken
//! from the energy ledger) as a constant power, the trapezoidal rule (Crank-Nicolson) on the
//! linear two-node system: A-stable, second order, and conservative by construction: summing
//! the two rows gives `C_s·ΔT_s + C_b·ΔT_b = E − Q`, with `Q = Δt·H·(T̄_b − T_h)` the convected
//! heat at the period's mean body temperature, which is booked. The balance therefore closes to
//! rounding. The thermal time constants (`C_s/G` = 7.5 s, `C_b/H` = 400 s) are thousands of
//! periods, so a per-period update costs nothing measurable in accuracy (the convergence test
//! covers it) and little in time (a 2×2 multiply per period).

use crate::declare::{parameters, range};

parameters! {
    /// Lining heat: friction surfaces and pressure plate + flywheel as two thermal nodes
    /// (docs/MODEL.md §6.5; all R, for a 228 mm single-plate clutch).
    pub struct ThermalParams {
        /// `C_s` \[J/K\], heat capacity of the friction surfaces (linings and the faces they heat
        /// within a second). Default 300 (R).
        surface_capacity: f64 = 300.0, "R",
            range(1.0, 1e5, "J/K", "≈ 300 J/K");
        /// `C_b` \[J/K\], heat capacity of pressure plate and flywheel. Default 4000 (R: ≈ 9 kg of
        /// cast iron).
        body_capacity: f64 = 4000.0, "R",
            range(10.0, 1e6, "J/K", "≈ 4000 J/K");
        /// `G` \[W/K\], conductance from the surfaces into the body. Default 40 (R).
        conductance: f64 = 40.0, "R",
            range(0.0, 1e4, "W/K", "≈ 40 W/K");
        /// `H` \[W/K\], convection from the body to the bell housing. Default 10 (R).
        convection: f64 = 10.0, "R",
            range(0.0, 1e4, "W/K", "≈ 10 W/K");
        /// `T_h` \[°C\], bell-housing air temperature. Default 60 (R).
        housing_temperature: f64 = 60.0, "R",
            range(-40.0, 150.0, "°C", "≈ 60 °C");
        /// Temperature of both nodes at the start of an episode \[°C\] (unless the environment
        /// carries them over, `carry_temperatures`). Default 60 (R: in equilibrium with the housing).
        initial_temperature: f64 = 60.0, "R",
            range(-40.0, 600.0, "°C", "≈ 60 °C");
    }
}

/// Temperatures of the two nodes \[°C\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThermalState {
    /// `T_s`, friction surfaces.
    pub surface: f64,
    /// `T_b`, pressure plate and flywheel.
    pub body: f64,
}

/// The two-node model discretised for one control period.
#[derive(Debug, Clone, PartialEq)]
pub struct Thermal {
    p: ThermalParams,
    dt: f64,
    /// `(C + Δt/2·A)⁻¹`, row-major, with `A = [[G, −G], [−G, G + H]]`.
    inverse: [[f64; 2]; 2],
}

impl Thermal {
    /// Discretises for control period `dt` \[s\].
    pub fn new(p: &ThermalParams, dt: f64) -> Self {
        let (g, h) = (p.conductance, p.convection);
        let half = 0.5 * dt;
        let m = [
            [p.surface_capacity + half * g, -half * g],
            [-half * g, p.body_capacity + half * (g + h)],
        ];
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        Self {
            p: p.clone(),
            dt,
            inverse: [
                [m[1][1] / det, -m[0][1] / det],
                [-m[1][0] / det, m[0][0] / det],
            ],
        }
    }

    /// The parameters.
    pub fn params(&self) -> &ThermalParams {
        &self.p
    }

    /// Both nodes at the initial temperature.
    pub fn initial(&self) -> ThermalState {
        ThermalState {
            surface: self.p.initial_temperature,
            body: self.p.initial_temperature,
        }
    }

    /// Advances over one period with `heat` \[J\] dissipated at the surface; returns the heat
    /// convected to the housing over the period \[J\].
    #[inline]
    pub fn step(&self, s: &mut ThermalState, heat: f64) -> f64 {
        let (g, h, dt) = (self.p.conductance, self.p.convection, self.dt);
        let flow = g * (s.surface - s.body);
        let loss = h * (s.body - self.p.housing_temperature);
        let r = [heat - dt * flow, dt * (flow - loss)];
        let m = &self.inverse;
        let du = [
            m[0][0] * r[0] + m[0][1] * r[1],
            m[1][0] * r[0] + m[1][1] * r[1],
        ];
        let convected = dt * (loss + 0.5 * h * du[1]);
        s.surface += du[0];
        s.body += du[1];
        convected
    }

    /// Heat stored in the nodes above `reference` \[J\]: `C_s·(T_s − T_ref) + C_b·(T_b − T_ref)`.
    pub fn stored_heat(&self, s: &ThermalState, reference: f64) -> f64 {
        self.p.surface_capacity * (s.surface - reference)
            + self.p.body_capacity * (s.body - reference)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closes_the_balance_and_relaxes_to_the_housing() {
        let p = ThermalParams {
            initial_temperature: 150.0,
            ..ThermalParams::default()
        };
        let th = Thermal::new(&p, 1e-3);
        let mut s = th.initial();
        let (mut input, mut out) = (0.0, 0.0);
        for k in 0..200_000 {
            let heat = if k < 500 { 20.0 } else { 0.0 }; // 20 kW for 0.5 s
            input += heat;
            out += th.step(&mut s, heat);
        }
        let stored = th.stored_heat(&s, 150.0);
        assert!(
            (stored + out - input).abs() < 1e-9 * input,
            "{stored} {out} {input}"
        );
        // After 200 s the body has relaxed towards 60 °C with its ≈ 400 s time constant.
        assert!(s.body < 150.0 && s.body > p.housing_temperature, "{s:?}");
        // The surface trails the cooling body by ≈ its cooling rate × C_s/G (0.15 K/s × 7.5 s).
        assert!((s.surface - s.body).abs() < 2.0, "{s:?}");
    }
}
