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

use crate::declare::{parameters, range, table, within};
use crate::numeric::{gather_fields, Real, Table};

parameters! {
    /// Pressure plate, cushion (clamp) spring and lining contact.
    pub struct PlateParams {
        /// `m_c2` \[kg\], pressure plate mass. Default 3 (R).
        mass: f64 = 3.0, "R",
            range(0.3, 30.0, "kg", "default 3");
        /// `b_c2` \[N s/m\], plate damping. Default 1000 (R).
        damping: f64 = 1000.0, "R",
            range(0.0, 1e5, "N s/m", "default 1000");
        /// `x_c2,max` \[m\], lift stop. Default 2e-3 (R).
        lift_stop: f64 = 2e-3, "R",
            range(2e-4, 2e-2, "m", "default 2e-3");
        /// `f_cu(x_c2)` \[N over m\], cushion spring pushing the plate closed.
        /// Default `4.5e3 N + 0.5e6 N/m · x_c2` on 0..2 mm (R).
        cushion: Table = Table::new(vec![0.0, 2e-3], vec![4.5e3, 4.5e3 + 0.5e6 * 2e-3]), "R",
            table(
                within(-0.01, 0.05, "m", "plate lifts: at most a few mm"),
                within(-1e4, 1e5, "N", "default 4.5-5.5 kN; clamp loads of 2-30 kN"),
            );
        /// `k_1` \[N/m\], lining contact stiffness: `n_c = k_1·(x_kiss − x_c2)` for
        /// `x_c2 < x_kiss`. Default 2e7 (R).
        lining_stiffness: f64 = 2e7, "R",
            range(2e5, 2e9, "N/m", "default 2e7");
        /// `x_kiss = k_2/k_1` \[m\], travel over which the clamp load builds up. Default 0.7e-3 (docs/MODEL.md).
        kiss_travel: f64 = 0.7e-3, "P",
            range(5e-5, 5e-3, "m", "default 0.7e-3");
        /// `b_cu` \[N s/m\], damping of the lining contact (the hysteresis of the cushion
        /// segments), acting on the plate only while it touches (`x_c2 < x_kiss`), in addition to
        /// `b_c2`. Default 8e3 (R: ζ ≈ 0.5 at `k_1`, `2·0.5·sqrt(k_1·m_c2)` = 7.7e3; without it the
        /// plate lands at ≈ 0.3 m/s on a contact of ζ ≈ 0.065 and bounces).
        contact_damping: f64 = 8e3, "R",
            range(0.0, 1e6, "N s/m", "ζ ≈ 0.5 at k_1 is ≈ 8e3");
        /// Kiss-point offset from lining wear \[m\]: the lining contact starts at
        /// `x_kiss + offset` instead of `x_kiss` (positive: the plate touches earlier on closing).
        /// Default 0 (R; randomised as `kiss_point_offset`, −0.3 … +0.3 mm). The baselines' nominal
        /// model does not know it.
        kiss_point_offset: f64 = 0.0, "R",
            range(-0.5e-3, 0.5e-3, "m", "wear moves the kiss point by ≈ ±0.3 mm");
    }
    relations(s, v) {
        if s.lift_stop <= s.contact_position() {
            v.broken(
                "lift_stop",
                s.lift_stop,
                "must exceed kiss_travel (the plate must lift clear)",
            );
        }
    }
}

impl PlateParams {
    /// `k_2 = k_1·x_kiss` \[N\], the clamp load at `x_c2 = 0`.
    pub fn k2(&self) -> f64 {
        self.lining_stiffness * self.kiss_travel
    }

    /// `x_kiss + offset` \[m\], where the lining contact starts.
    pub fn contact_position(&self) -> f64 {
        self.kiss_travel + self.kiss_point_offset
    }
}

/// Penetration \[m\] over which the contact damping rises from 0 to `b_cu` (R: small against
/// the 0.7 mm kiss travel and the ≈ 0.1 mm penetration of a landing at 0.3 m/s).
pub const CONTACT_DAMPING_RAMP: f64 = 20e-6;

/// Plate position and velocity.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlateState<T = f64> {
    /// `x_c2` \[m\], 0 = fully clamped, positive lifting.
    pub x: T,
    /// `v_c2` \[m/s\].
    pub v: T,
}
gather_fields!(PlateState { x, v });

/// The plate with its derived constants, of one env (`T = f64`) or of a lane group.
#[derive(Debug, Clone, PartialEq)]
pub struct Plate<T: Real = f64> {
    /// `m_c2` \[kg\].
    mass: T,
    /// `b_c2` \[N s/m\].
    damping: T,
    /// Lift stop \[m\].
    lift_stop: T,
    /// `k_1` \[N/m\], lining stiffness.
    lining_stiffness: T,
    /// `x_kiss + offset` \[m\], where the contact starts (wear, `kiss_point_offset`).
    kiss: T,
    /// `c_r` \[-\], lever ratio bearing to plate.
    lever_ratio: T,
    /// `1/m_c2` \[1/kg\].
    inv_mass: T,
    /// `b_cu / CONTACT_DAMPING_RAMP` \[N s/m²\].
    contact_damping_slope: T,
    /// `f_cu(x_c2)` \[N\], the cushion spring.
    cushion: T::Each<Table>,
}
gather_fields!(Plate {
    mass,
    damping,
    lift_stop,
    lining_stiffness,
    kiss,
    lever_ratio,
    inv_mass,
    contact_damping_slope;
    cushion
});

impl Plate {
    /// Derived constants; `lever_ratio` is `c_r`.
    pub fn new(p: &PlateParams, lever_ratio: f64) -> Self {
        Self {
            mass: p.mass,
            damping: p.damping,
            lift_stop: p.lift_stop,
            lining_stiffness: p.lining_stiffness,
            kiss: p.contact_position(),
            lever_ratio,
            inv_mass: 1.0 / p.mass,
            contact_damping_slope: p.contact_damping / CONTACT_DAMPING_RAMP,
            cushion: p.cushion.clone(),
        }
    }

    /// Static plate position for bearing force `f_b` \[N\] (bisection; the net force falls
    /// monotonically in `x_c2` by consistency check 3), clamped at the lift stop.
    pub fn equilibrium(&self, f_b: f64) -> f64 {
        let stop = self.lift_stop;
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
}

impl<T: Real> Plate<T> {
    /// Clamp load `n_c` \[N\] at plate position `x` \[m\] (eq. 13).
    #[inline(always)]
    pub fn clamp_load(&self, x: T) -> T {
        T::select(
            x.lt(self.kiss),
            self.lining_stiffness * (self.kiss - x),
            T::splat(0.0),
        )
    }

    /// Cushion spring force `f_cu(x)` \[N\].
    #[inline(always)]
    pub fn cushion(&self, x: T) -> T {
        T::lookup(&self.cushion, x)
    }

    /// Net force on the plate without damping \[N\] (positive lifting).
    #[inline(always)]
    pub fn net_force(&self, x: T, f_b: T) -> T {
        self.lever_ratio * f_b - self.cushion(x) + self.clamp_load(x)
    }

    /// Damping \[N s/m\] at `x`: `b_c2` plus the contact damping, rising over
    /// [`CONTACT_DAMPING_RAMP`] of penetration.
    #[inline(always)]
    pub fn damping(&self, x: T) -> T {
        let depth = (self.kiss - x).clamp(T::splat(0.0), T::splat(CONTACT_DAMPING_RAMP));
        self.damping + self.contact_damping_slope * depth
    }

    /// The inelastic lift stop: the position held at it, no velocity into it.
    #[inline(always)]
    fn stop(&self, x: T, v: T) -> PlateState<T> {
        let above = x.gt(self.lift_stop);
        PlateState {
            x: T::select(above, self.lift_stop, x),
            v: T::select(above, v.min(T::splat(0.0)), v),
        }
    }

    /// Semi-implicit Euler step over `h` \[s\] under Belleville force `f_b` \[N\]: velocity
    /// (damping implicit), then position; inelastic lift stop.
    #[inline(always)]
    pub fn step(&self, s: PlateState<T>, f_b: T, h: T) -> PlateState<T> {
        let force = self.net_force(s.x, f_b);
        let v = (self.mass * s.v + h * force) / (self.mass + h * self.damping(s.x));
        self.stop(s.x + h * v, v)
    }

    /// The adjoint of [`Plate::step`]: position with the old velocity, then the velocity
    /// under the force at the new position (damping explicit).
    #[inline(always)]
    pub fn step_adjoint(&self, s: PlateState<T>, f_b: T, h: T) -> PlateState<T> {
        let PlateState { x, v } = self.stop(s.x + h * s.v, s.v);
        let v = v + h * (self.net_force(x, f_b) - self.damping(x) * v) * self.inv_mass;
        // The stop holds the plate.
        let at_stop = x.ge(self.lift_stop);
        PlateState {
            x,
            v: T::select(at_stop, v.min(T::splat(0.0)), v),
        }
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
