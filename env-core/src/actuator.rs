//! Slave chamber (MODEL.md eq. 9), release bearing (eq. 10) and Belleville spring with
//! hysteresis (eq. 12).
//!
//! The Belleville force is split into the mean curve `f_m(x) = (f_be + f_bc)/2` and a
//! hysteresis force `f_h ∈ [−Δ/2, +Δ/2]`, `Δ = f_be − f_bc`, that behaves like dry friction on
//! the bearing: `+Δ/2` while it moves in `+x` (so `f_b = f_be`), `−Δ/2` while it moves in `−x`
//! (`f_b = f_bc`), and at rest whatever holds it still (the stick band). It is resolved by
//! Moreau's time-stepping for set-valued friction: per sub-step, if a force inside the band
//! can stop the bearing, it stops exactly; else the band edge acts. No velocity threshold, no
//! stiff regularisation, no chatter; a quasi-static push and release traces the loop.
//!
//! Chamber: `ṗ_2 = β/(V_0 + A_c·x_c1)·(q_2 − A_c·v_c1)`, explicit with the end-of-step line
//! flow and the start-of-step bearing velocity (the bearing then sees the new pressure: a
//! symplectic pairing of the chamber-bearing oscillator). No cavitation model: `p_2` is
//! clamped at the tank pressure `p_0`.

use crate::params::{ActuatorParams, FluidParams};
use crate::table::TablePair;

/// Bearing position, velocity and the Belleville force it feels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BearingState {
    /// `x_c1` [m], positive opening.
    pub x: f64,
    /// `v_c1` [m/s].
    pub v: f64,
    /// `f_b` [N], Belleville force on the bearing (within `[f_bc, f_be]`).
    pub f_b: f64,
}

/// The actuator with its derived constants.
#[derive(Debug, Clone, PartialEq)]
pub struct Actuator {
    p: ActuatorParams,
    /// `β` [Pa].
    bulk_modulus: f64,
    /// Engage and disengage curves on one grid.
    belleville: TablePair,
}

impl Actuator {
    /// Derived constants.
    pub fn new(p: &ActuatorParams, fluid: &FluidParams) -> Self {
        Self {
            p: p.clone(),
            bulk_modulus: fluid.chamber_bulk_modulus,
            belleville: TablePair::new(&p.belleville_engage, &p.belleville_disengage),
        }
    }

    /// The parameters.
    pub fn params(&self) -> &ActuatorParams {
        &self.p
    }

    /// `(f_be, f_bc)` [N] at bearing position `x` [m].
    #[inline]
    pub fn belleville(&self, x: f64) -> (f64, f64) {
        self.belleville.eval(x)
    }

    /// Mean Belleville curve `(f_be + f_bc)/2` [N] (control model, MODEL.md eq. 18).
    pub fn mean_belleville(&self, x: f64) -> f64 {
        let (e, c) = self.belleville(x);
        0.5 * (e + c)
    }

    /// Chamber volume `V_0 + A_c·x_c1` [m³].
    #[inline]
    pub fn volume(&self, x: f64) -> f64 {
        self.p.dead_volume + self.p.piston_area * x
    }

    /// Explicit step of the chamber pressure over `h` [s]; clamped at `p_0` (no cavitation).
    #[inline]
    pub fn step_chamber(
        &self,
        p_2: f64,
        q_2: f64,
        bearing: &BearingState,
        h: f64,
        p_0: f64,
    ) -> f64 {
        let dp =
            self.bulk_modulus / self.volume(bearing.x) * (q_2 - self.p.piston_area * bearing.v);
        (p_2 + h * dp).max(p_0)
    }

    /// One sub-step of the bearing under chamber pressure `p_2` [Pa] (Moreau time-stepping of
    /// the hysteresis band, implicit damping, inelastic stops at 0 and `x_c1,max`).
    #[inline]
    pub fn step_bearing(&self, s: BearingState, p_2: f64, h: f64) -> BearingState {
        let p = &self.p;
        let (e, c) = self.belleville(s.x);
        let (mean, half_band) = (0.5 * (e + c), 0.5 * (e - c));
        // Momentum the bearing would have with no hysteresis force, per unit step: the
        // hysteresis force that would stop it exactly is `impulse / h`.
        let impulse = p.bearing_mass * s.v + h * (p.piston_area * p_2 - mean);
        let (f_h, mut v) = if impulse.abs() <= h * half_band {
            (impulse / h, 0.0)
        } else {
            let f_h = half_band.copysign(impulse);
            (
                f_h,
                (impulse - h * f_h) / (p.bearing_mass + h * p.bearing_damping),
            )
        };
        let mut x = s.x + h * v;
        if x < 0.0 {
            x = 0.0;
            v = 0.0;
        } else if x > p.bearing_travel {
            x = p.bearing_travel;
            v = 0.0;
        }
        BearingState {
            x,
            v,
            f_b: mean + f_h,
        }
    }

    /// `A_c` [m²].
    pub fn piston_area(&self) -> f64 {
        self.p.piston_area
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holds_inside_the_band_and_slides_outside() {
        let a = Actuator::new(&ActuatorParams::default(), &FluidParams::default());
        let x = 3e-3;
        let (e, c) = a.belleville(x);
        let area = a.piston_area();
        let rest = BearingState { x, v: 0.0, f_b: c };
        // A pressure force between the curves holds the bearing still, f_b balances it.
        let mid = a.step_bearing(rest, 0.5 * (e + c) / area, 1e-5);
        assert_eq!(mid.v, 0.0);
        assert!((mid.f_b - 0.5 * (e + c)).abs() < 1e-9);
        // Above f_be it moves out and feels f_be; below f_bc it moves in and feels f_bc.
        let out = a.step_bearing(rest, 1.1 * e / area, 1e-5);
        assert!(out.v > 0.0 && (out.f_b - e).abs() < 1e-9);
        let back = a.step_bearing(rest, 0.9 * c / area, 1e-5);
        assert!(back.v < 0.0 && (back.f_b - c).abs() < 1e-9);
    }
}
