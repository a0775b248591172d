//! Pressure plate (docs/MODEL.md eq. 11), cushion spring and clamp load (eq. 13).
//!
//! `m_c2·v̇_c2 = −(b_c2 + b_cu·[x_c2 < x_kiss])·v_c2 + c_r·f_b − f_cu(x_c2) + n_c(x_c2)`, with the
//! lining contact `n_c = k_1·(x_kiss − x_c2)` for `x_c2 < x_kiss` (`k_2 = k_1·x_kiss` at
//! `x_c2 = 0`), else 0. The contact damping `b_cu` (docs/MODEL.md §6) acts only while the plate
//! touches, rising linearly over the first [`CONTACT_DAMPING_RAMP`] of penetration (so that the
//! force stays continuous at the first touch, which keeps the scheme second order; Hunt and
//! Crossley's contact damping grows with the penetration for the same reason). It damps the
//! landing (ζ ≈ 0.5) and is not part of the clamp load `n_c` that makes
//! the friction torque (at the clamping speeds of an engagement, mm/s, it would add ≈ 10 N to
//! kilonewtons). Its power `b_cu·v_c2²` leaves the plate, which no driveline ledger books.
//! Contact is stiff (`sqrt(k_1/m_c2)` ≈ 2600 rad/s) but its period spans ≈ 100 default
//! sub-steps, so Störmer-Verlet ([`Plate::step`] then [`Plate::step_adjoint`] over half
//! sub-steps) steps it without ringing; the lift stop is inelastic. The contact law is continued linearly below `x_c2 = 0`, which the
//! plate never reaches (the load there, `k_2`, is three times the cushion preload).

use crate::params::PlateParams;
use crate::table::Table;

/// Penetration \[m\] over which the contact damping rises from 0 to `b_cu` (R: small against
/// the 0.7 mm kiss travel and the ≈ 0.1 mm penetration of a landing at 0.3 m/s).
pub const CONTACT_DAMPING_RAMP: f64 = 20e-6;

/// Plate position and velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlateState {
    /// `x_c2` \[m\], 0 = fully clamped, positive lifting.
    pub x: f64,
    /// `v_c2` \[m/s\].
    pub v: f64,
}

/// The plate with its derived constants.
#[derive(Debug, Clone, PartialEq)]
pub struct Plate {
    p: PlateParams,
    lever_ratio: f64,
    /// `1/m_c2` \[1/kg\].
    inv_mass: f64,
    /// `b_cu / CONTACT_DAMPING_RAMP` \[N s/m²\].
    contact_damping_slope: f64,
    /// `x_kiss + offset` \[m\], where the contact starts (wear, `kiss_point_offset`).
    kiss: f64,
}

impl Plate {
    /// Derived constants; `lever_ratio` is `c_r`.
    pub fn new(p: &PlateParams, lever_ratio: f64) -> Self {
        Self {
            p: p.clone(),
            lever_ratio,
            inv_mass: 1.0 / p.mass,
            contact_damping_slope: p.contact_damping / CONTACT_DAMPING_RAMP,
            kiss: p.contact_position(),
        }
    }

    /// The parameters.
    pub fn params(&self) -> &PlateParams {
        &self.p
    }

    /// Clamp load `n_c(x_c2)` \[N\].
    #[inline]
    pub fn clamp_load(&self, x: f64) -> f64 {
        if x < self.kiss {
            self.p.lining_stiffness * (self.kiss - x)
        } else {
            0.0
        }
    }

    /// Cushion spring `f_cu(x_c2)` \[N\].
    #[inline]
    pub fn cushion(&self, x: f64) -> f64 {
        self.cushion_table().eval(x)
    }

    fn cushion_table(&self) -> &Table {
        &self.p.cushion
    }

    /// Net static force on the plate \[N\] for bearing force `f_b` (positive lifts).
    #[inline]
    pub fn net_force(&self, x: f64, f_b: f64) -> f64 {
        self.lever_ratio * f_b - self.cushion(x) + self.clamp_load(x)
    }

    /// Static plate position for bearing force `f_b` \[N\] (bisection; the net force falls
    /// monotonically in `x_c2` by consistency check 3), clamped at the lift stop.
    pub fn equilibrium(&self, f_b: f64) -> f64 {
        let stop = self.p.lift_stop;
        if self.net_force(stop, f_b) >= 0.0 {
            return stop;
        }
        let (mut lo, mut hi) = (-stop, stop);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if self.net_force(mid, f_b) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    /// Damping \[N s/m\] at position `x`: `b_c2`, plus the contact damping while in contact
    /// (`b_cu` beyond [`CONTACT_DAMPING_RAMP`] of penetration, linear below).
    #[inline]
    pub fn damping(&self, x: f64) -> f64 {
        let depth = (self.kiss - x).clamp(0.0, CONTACT_DAMPING_RAMP);
        self.p.damping + self.contact_damping_slope * depth
    }

    /// Semi-implicit Euler step (the first half of Störmer-Verlet) over `h` \[s\] under bearing
    /// force `f_b` \[N\].
    #[inline]
    pub fn step(&self, s: PlateState, f_b: f64, h: f64) -> PlateState {
        let p = &self.p;
        let force = self.net_force(s.x, f_b);
        let mut v = (p.mass * s.v + h * force) / (p.mass + h * self.damping(s.x));
        let mut x = s.x + h * v;
        if x > p.lift_stop {
            x = p.lift_stop;
            v = v.min(0.0);
        }
        PlateState { x, v }
    }

    /// The adjoint of [`Plate::step`]: position first with the old velocity (lift stop
    /// applied), then the velocity under the force at the new position, damping explicit.
    #[inline]
    pub fn step_adjoint(&self, s: PlateState, f_b: f64, h: f64) -> PlateState {
        let p = &self.p;
        let mut v = s.v;
        let mut x = s.x + h * v;
        if x > p.lift_stop {
            x = p.lift_stop;
            v = v.min(0.0);
        }
        v += h * (self.net_force(x, f_b) - self.damping(x) * v) * self.inv_mass;
        if x >= p.lift_stop {
            v = v.min(0.0); // the stop holds the plate
        }
        PlateState { x, v }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kiss_point_offset_moves_the_contact() {
        let nominal = PlateParams::default();
        for offset in [-0.3e-3, 0.0, 0.3e-3] {
            let p = PlateParams {
                kiss_point_offset: offset,
                ..nominal.clone()
            };
            let plate = Plate::new(&p, 4.0);
            let kiss = nominal.kiss_travel + offset;
            // No load above the moved kiss point, the lining rate just below it.
            assert_eq!(plate.clamp_load(kiss + 1e-9), 0.0);
            let below = plate.clamp_load(kiss - 1e-6);
            assert!(
                (below - p.lining_stiffness * 1e-6).abs() < 1e-6 * below,
                "{below}"
            );
            // The clamp load at a given lift shifts by k_1·offset.
            let shift = plate.clamp_load(0.3e-3) - Plate::new(&nominal, 4.0).clamp_load(0.3e-3);
            assert!(
                (shift - p.lining_stiffness * offset).abs() < 1e-6,
                "{shift}"
            );
        }
    }
}
