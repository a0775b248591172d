//! Slave chamber (docs/MODEL.md eq. 9), release bearing (eq. 10) and Belleville spring with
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
//! Chamber: `ṗ_2 = β/(V_0 + A_c·x_c1)·(q_2 − A_c·v_c1)`, explicit with the line flow and
//! the piston's displacement over the step (the plant's scheme pairs it symplectically with
//! the bearing, see `plant.rs`). No cavitation model: `p_2` is clamped at the tank pressure
//! `p_0`.

use crate::params::{ActuatorParams, FluidParams};
use crate::table::TablePair;

/// Bearing position, velocity and the Belleville force it feels (build it with
/// [`Actuator::bearing`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BearingState {
    /// `x_c1` \[m\], positive opening.
    pub x: f64,
    /// `v_c1` \[m/s\].
    pub v: f64,
    /// `f_b` \[N\], Belleville force on the bearing (within `[f_bc, f_be]`).
    pub f_b: f64,
    /// `(f_be, f_bc)` at `x`: the look-up that the next step starts from.
    band: (f64, f64),
}

/// The actuator with its derived constants.
#[derive(Debug, Clone, PartialEq)]
pub struct Actuator {
    p: ActuatorParams,
    /// `β` \[Pa\].
    bulk_modulus: f64,
    /// Engage and disengage curves on one grid.
    belleville: TablePair,
    /// `1/m_c1` \[1/kg\].
    inv_mass: f64,
}

impl Actuator {
    /// Derived constants.
    pub fn new(p: &ActuatorParams, fluid: &FluidParams) -> Self {
        Self {
            p: p.clone(),
            bulk_modulus: fluid.chamber_bulk(),
            belleville: TablePair::new(&p.belleville_engage, &p.belleville_disengage),
            inv_mass: 1.0 / p.bearing_mass,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &ActuatorParams {
        &self.p
    }

    /// `(f_be, f_bc)` \[N\] at bearing position `x` \[m\].
    #[inline]
    pub fn belleville(&self, x: f64) -> (f64, f64) {
        self.belleville.eval(x)
    }

    /// Mean Belleville curve `(f_be + f_bc)/2` \[N\] (control model, docs/MODEL.md eq. 18).
    pub fn mean_belleville(&self, x: f64) -> f64 {
        let (e, c) = self.belleville(x);
        0.5 * (e + c)
    }

    /// Chamber volume `V_0 + A_c·x_c1` \[m³\].
    #[inline]
    pub fn volume(&self, x: f64) -> f64 {
        self.p.dead_volume + self.p.piston_area * x
    }

    /// Explicit step of the chamber pressure over `h` \[s\] with the line flow `q_2` \[m³/s\]
    /// and the piston displacement `dx` \[m\] of the step, at bearing position `x` \[m\];
    /// clamped at `p_0` (no cavitation). The displacement (not a velocity) lets the plant
    /// charge the chamber exactly the volume the piston swept, stops included.
    #[inline]
    pub fn step_chamber(&self, p_2: f64, q_2: f64, x: f64, dx: f64, h: f64, p_0: f64) -> f64 {
        let dp = self.bulk_modulus / self.volume(x) * (h * q_2 - self.p.piston_area * dx);
        (p_2 + dp).max(p_0)
    }

    /// The bearing at `x` \[m\] with velocity `v` \[m/s\] and Belleville force `f_b` \[N\].
    #[inline]
    pub fn bearing(&self, x: f64, v: f64, f_b: f64) -> BearingState {
        BearingState {
            x,
            v,
            f_b,
            band: self.belleville(x),
        }
    }

    /// One sub-step of the bearing under chamber pressure `p_2` \[Pa\] (Moreau time-stepping of
    /// the hysteresis band, implicit damping, inelastic stops at 0 and `x_c1,max`): velocity,
    /// then position. `f_b` is the force at the new position.
    #[inline]
    pub fn step_bearing(&self, s: BearingState, p_2: f64, h: f64) -> BearingState {
        let (f_h, v) = self.kick(s.v, s.band, p_2, h, true);
        if v == 0.0 {
            // Held in the band (or at rest against a stop): the force that holds it.
            let f_b = 0.5 * (s.band.0 + s.band.1) + f_h;
            return BearingState { v, f_b, ..s };
        }
        let (x, v) = self.drift(s.x, v, h);
        // Sliding: the band edge at the new position, so that the plate sees the force of
        // the end of the step (of the middle of the full sub-step in the plant's scheme).
        let band = if x == s.x { s.band } else { self.belleville(x) };
        let f_b = if f_h > 0.0 { band.0 } else { band.1 };
        BearingState { x, v, f_b, band }
    }

    /// The adjoint of [`Actuator::step_bearing`]: position first with the old velocity
    /// (stops applied), then the Moreau velocity update at the new position, damping explicit
    /// (the two halves together treat it by the trapezoidal rule).
    #[inline]
    pub fn step_bearing_adjoint(&self, s: BearingState, p_2: f64, h: f64) -> BearingState {
        let (x, v) = self.drift(s.x, s.v, h);
        let band = if x == s.x { s.band } else { self.belleville(x) };
        let (f_h, mut v) = self.kick(v, band, p_2, h, false);
        // A stop holds the bearing: no velocity into it.
        if (x <= 0.0 && v < 0.0) || (x >= self.p.bearing_travel && v > 0.0) {
            v = 0.0;
        }
        let f_b = 0.5 * (band.0 + band.1) + f_h;
        BearingState { x, v, f_b, band }
    }

    /// Moreau velocity update over `h` \[s\] with the band `(f_be, f_bc)`: `(f_h, v)`. If a
    /// hysteresis force inside the band can stop the bearing, it stops exactly; else the band
    /// edge acts against the motion.
    #[inline(always)]
    fn kick(&self, v: f64, band: (f64, f64), p_2: f64, h: f64, implicit: bool) -> (f64, f64) {
        let p = &self.p;
        let (mean, half_band) = (0.5 * (band.0 + band.1), 0.5 * (band.0 - band.1));
        // Momentum the bearing would have with no hysteresis force: the hysteresis force
        // that would stop it exactly is `impulse / h`.
        let explicit_damping = if implicit { 0.0 } else { p.bearing_damping * v };
        let impulse = p.bearing_mass * v + h * (p.piston_area * p_2 - mean - explicit_damping);
        if impulse.abs() <= h * half_band {
            return (impulse / h, 0.0);
        }
        let f_h = half_band.copysign(impulse);
        let v = if implicit {
            (impulse - h * f_h) / (p.bearing_mass + h * p.bearing_damping)
        } else {
            (impulse - h * f_h) * self.inv_mass
        };
        (f_h, v)
    }

    /// Position over `h` \[s\] at velocity `v`, inelastic stops at 0 and `x_c1,max`.
    #[inline(always)]
    fn drift(&self, x: f64, v: f64, h: f64) -> (f64, f64) {
        let x = x + h * v;
        if x < 0.0 {
            (0.0, v.max(0.0))
        } else if x > self.p.bearing_travel {
            (self.p.bearing_travel, v.min(0.0))
        } else {
            (x, v)
        }
    }

    /// `A_c` \[m²\].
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
        let rest = a.bearing(x, 0.0, c);
        // A pressure force between the curves holds the bearing still, f_b balances it.
        // Above f_be it moves out and feels f_be; below f_bc it moves in and feels f_bc (at
        // the position it reaches). The adjoint step agrees from rest.
        for step in [Actuator::step_bearing, Actuator::step_bearing_adjoint] {
            let mid = step(&a, rest, 0.5 * (e + c) / area, 1e-5);
            assert_eq!((mid.x, mid.v), (x, 0.0));
            assert!((mid.f_b - 0.5 * (e + c)).abs() < 1e-9);
            let out = step(&a, rest, 1.1 * e / area, 1e-5);
            assert!(out.v > 0.0 && (out.f_b - a.belleville(out.x).0).abs() < 1e-9);
            let back = step(&a, rest, 0.9 * c / area, 1e-5);
            assert!(back.v < 0.0 && (back.f_b - a.belleville(back.x).1).abs() < 1e-9);
        }
    }
}
