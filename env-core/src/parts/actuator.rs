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
//! the bearing, see `crate::plant`). No cavitation model: `p_2` is clamped at the tank pressure
//! `p_0`.

use super::fluid::FluidParams;
use crate::declare::{parameters, range, table, within};
use crate::numeric::{gather_fields, Real, Table, TablePair};

parameters! {
    /// Slave chamber, release bearing and Belleville (diaphragm) spring, all at the bearing.
    pub struct ActuatorParams {
        /// `A_c` \[m²\], piston area. Default 7e-4 (R: 30 mm bore).
        piston_area: f64 = 7e-4, "R",
            range(7e-5, 7e-3, "m²", "default 7e-4 (30 mm bore)");
        /// `V_0` \[m³\], chamber dead volume at `x_c1 = 0`. Default 1e-5 (R).
        dead_volume: f64 = 1e-5, "R",
            range(1e-7, 1e-3, "m³", "default 1e-5");
        /// `m_c1` \[kg\], moving mass of piston and bearing. Default 0.5 (R).
        bearing_mass: f64 = 0.5, "R",
            range(0.05, 5.0, "kg", "default 0.5");
        /// `b_c1` \[N s/m\], bearing damping. Default 100 (R).
        bearing_damping: f64 = 100.0, "R",
            range(0.0, 1e4, "N s/m", "default 100");
        /// `x_c1,max` \[m\], bearing travel; end stops at 0 and here. Default 9e-3 (R).
        bearing_travel: f64 = 9e-3, "R",
            range(1e-3, 0.05, "m", "default 9e-3; release travels of 5-15 mm");
        /// `f_be(x_c1)` \[N over m\], Belleville force while the bearing moves in `+x` (opening).
        /// Default: the Almen-László disc-spring shape `x·((h−x)(h−x/2)+t²)` with h = 7.1 mm,
        /// t = 4.3 mm, scaled to a 2.2 kN peak near 5 mm (1.9 kN at 9 mm), sampled every 0.5 mm (R).
        belleville_engage: Table = default_belleville_engage(), "R",
            table(
                within(-0.01, 0.05, "m", "bearing positions: travels of at most 50 mm"),
                within(-1e4, 1e5, "N", "default peak 2.2 kN; diaphragm springs of 1-20 kN"),
            );
        /// `f_bc(x_c1)` \[N over m\], Belleville force while the bearing moves in `−x` (closing).
        /// Default 85 % of `f_be` (R).
        belleville_disengage: Table = default_belleville_engage().scaled(0.85), "R",
            table(
                within(-0.01, 0.05, "m", "bearing positions: travels of at most 50 mm"),
                within(-1e4, 1e5, "N", "default peak 1.9 kN; diaphragm springs of 1-20 kN"),
            );
        /// `c_r` \[-\], lever ratio from bearing force to plate force. Default 4 (R).
        lever_ratio: f64 = 4.0, "R",
            range(0.5, 20.0, "-", "default 4; diaphragm levers of 3-5");
    }
    relations(s, v) {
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
    }
}

/// Breakpoints \[m\] of the default Belleville tables.
fn belleville_grid() -> Vec<f64> {
    (0..19).map(|i| i as f64 * 0.5e-3).collect()
}

/// Default engage curve \[N\] at [`belleville_grid`] (see [`ActuatorParams::belleville_engage`]).
const BELLEVILLE_ENGAGE_N: [f64; 19] = [
    0.0, 497.8, 918.3, 1267.2, 1550.5, 1774.1, 1943.6, 2065.2, 2144.5, 2187.5, 2200.0, 2187.9,
    2157.0, 2113.2, 2062.4, 2010.5, 1963.2, 1926.5, 1906.1,
];

/// The default engage curve (see [`ActuatorParams::belleville_engage`]).
fn default_belleville_engage() -> Table {
    Table::new(belleville_grid(), BELLEVILLE_ENGAGE_N.to_vec())
}

/// Bearing position, velocity and the Belleville force it feels (build it with
/// [`Actuator::bearing`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BearingState<T = f64> {
    /// `x_c1` \[m\], positive opening.
    pub x: T,
    /// `v_c1` \[m/s\].
    pub v: T,
    /// `f_b` \[N\], Belleville force on the bearing (within `[f_bc, f_be]`).
    pub f_b: T,
    /// `(f_be, f_bc)` at `x`: the look-up that the next step starts from.
    band: (T, T),
}
gather_fields!(BearingState { x, v, f_b, band });

impl<T: Real> BearingState<T> {
    /// The bearing at `x` \[m\] with velocity `v` \[m/s\] and Belleville force `f_b` \[N\],
    /// its band not yet looked up (NaN): [`Actuator::banded`] completes it.
    #[inline(always)]
    pub(crate) fn unbanded(x: T, v: T, f_b: T) -> Self {
        let nan = T::splat(f64::NAN);
        Self {
            x,
            v,
            f_b,
            band: (nan, nan),
        }
    }

    /// `self` in the lanes of `mask`, `otherwise` in the others.
    #[inline(always)]
    pub(crate) fn select_where(self, mask: T::Mask, otherwise: Self) -> Self {
        let pick = |a: T, b: T| T::select(mask, a, b);
        Self {
            x: pick(self.x, otherwise.x),
            v: pick(self.v, otherwise.v),
            f_b: pick(self.f_b, otherwise.f_b),
            band: (
                pick(self.band.0, otherwise.band.0),
                pick(self.band.1, otherwise.band.1),
            ),
        }
    }
}

/// The actuator with its derived constants, of one env (`T = f64`) or of a lane group.
#[derive(Debug, Clone, PartialEq)]
pub struct Actuator<T: Real = f64> {
    /// `V_0` \[m³\], chamber volume at `x_c1 = 0`.
    dead_volume: T,
    /// `A_c` \[m²\].
    piston_area: T,
    /// `m_c1` \[kg\].
    bearing_mass: T,
    /// `b_c1` \[N s/m\].
    bearing_damping: T,
    /// `x_c1,max` \[m\].
    bearing_travel: T,
    /// `β` \[Pa\].
    bulk_modulus: T,
    /// `1/m_c1` \[1/kg\].
    inv_mass: T,
    /// Engage and disengage curves on one grid.
    belleville: T::Each<TablePair>,
}
gather_fields!(Actuator {
    dead_volume,
    piston_area,
    bearing_mass,
    bearing_damping,
    bearing_travel,
    bulk_modulus,
    inv_mass;
    belleville
});

impl Actuator {
    /// Derived constants.
    pub fn new(p: &ActuatorParams, fluid: &FluidParams) -> Self {
        Self {
            dead_volume: p.dead_volume,
            piston_area: p.piston_area,
            bearing_mass: p.bearing_mass,
            bearing_damping: p.bearing_damping,
            bearing_travel: p.bearing_travel,
            bulk_modulus: fluid.chamber_bulk(),
            inv_mass: 1.0 / p.bearing_mass,
            belleville: TablePair::new(&p.belleville_engage, &p.belleville_disengage),
        }
    }

    /// Mean Belleville curve `(f_be + f_bc)/2` \[N\] (control model, docs/MODEL.md eq. 18).
    pub fn mean_belleville(&self, x: f64) -> f64 {
        let (e, c) = self.belleville(x);
        0.5 * (e + c)
    }

    /// `A_c` \[m²\].
    pub fn piston_area(&self) -> f64 {
        self.piston_area
    }
}

impl<T: Real> Actuator<T> {
    /// `(f_be, f_bc)` \[N\] at bearing position `x` \[m\].
    #[inline(always)]
    pub fn belleville(&self, x: T) -> (T, T) {
        T::lookup_pair(&self.belleville, x)
    }

    /// Chamber volume `V_0 + A_c·x_c1` \[m³\].
    #[inline(always)]
    pub fn volume(&self, x: T) -> T {
        self.dead_volume + self.piston_area * x
    }

    /// Explicit step of the chamber pressure over `h` \[s\] with the line flow `q_2` \[m³/s\]
    /// and the piston displacement `dx` \[m\] of the step, at bearing position `x` \[m\];
    /// clamped at `p_0` (no cavitation). The displacement (not a velocity) lets the plant
    /// charge the chamber exactly the volume the piston swept, stops included.
    #[inline(always)]
    pub fn step_chamber(&self, p_2: T, q_2: T, x: T, dx: T, h: T, p_0: T) -> T {
        let dp = self.bulk_modulus / self.volume(x) * (h * q_2 - self.piston_area * dx);
        (p_2 + dp).max(p_0)
    }

    /// The bearing at `x` \[m\] with velocity `v` \[m/s\] and Belleville force `f_b` \[N\].
    #[inline(always)]
    pub fn bearing(&self, x: T, v: T, f_b: T) -> BearingState<T> {
        self.banded(
            BearingState::unbanded(x, v, f_b),
            &mut T::KeptPair::default(),
        )
    }

    /// `bearing` with its band looked up at its position (keeping the look-up's segments in
    /// `kept` for the next, [`Real::lookup_pair_kept`]).
    #[inline(always)]
    pub(crate) fn banded(
        &self,
        bearing: BearingState<T>,
        kept: &mut T::KeptPair,
    ) -> BearingState<T> {
        BearingState {
            band: T::lookup_pair_kept(&self.belleville, bearing.x, kept),
            ..bearing
        }
    }

    /// The band at `x`, or `band` where the bearing has not moved from `x_old` (the look-up
    /// is skipped when no lane moved).
    #[inline(always)]
    fn band_at(&self, x: T, x_old: T, band: (T, T), kept: &mut T::KeptPair) -> (T, T) {
        let still = x.eq(x_old);
        if T::all(still) {
            return band;
        }
        let (e, c) = T::lookup_pair_kept(&self.belleville, x, kept);
        (T::select(still, band.0, e), T::select(still, band.1, c))
    }

    /// One sub-step of the bearing under chamber pressure `p_2` \[Pa\] (Moreau time-stepping of
    /// the hysteresis band, implicit damping, inelastic stops at 0 and `x_c1,max`): velocity,
    /// then position. `f_b` is the force at the new position. `kept`: the band look-up's
    /// segments, kept from one step to the next (the same bits, fewer loads:
    /// [`Real::lookup_pair_kept`]; `&mut ()` for one env).
    #[inline(always)]
    pub fn step_bearing(
        &self,
        s: BearingState<T>,
        p_2: T,
        h: T,
        kept: &mut T::KeptPair,
    ) -> BearingState<T> {
        let (f_h, v) = self.kick(s.v, s.band, p_2, h, true);
        // Held inside the band: no motion, the force that holds it.
        let stuck = v.eq(T::splat(0.0));
        let f_b_stuck = T::splat(0.5) * (s.band.0 + s.band.1) + f_h;
        let (x, v_moved) = self.drift(s.x, v, h);
        let band = self.band_at(x, s.x, s.band, kept);
        let f_b = T::select(f_h.gt(T::splat(0.0)), band.0, band.1);
        BearingState {
            x: T::select(stuck, s.x, x),
            v: T::select(stuck, v, v_moved),
            f_b: T::select(stuck, f_b_stuck, f_b),
            band: (
                T::select(stuck, s.band.0, band.0),
                T::select(stuck, s.band.1, band.1),
            ),
        }
    }

    /// The adjoint of [`Actuator::step_bearing`]: position first with the old velocity
    /// (stops applied), then the Moreau velocity update at the new position, damping explicit
    /// (the two halves together treat it by the trapezoidal rule). `kept` as in
    /// [`Actuator::step_bearing`].
    #[inline(always)]
    pub fn step_bearing_adjoint(
        &self,
        s: BearingState<T>,
        p_2: T,
        h: T,
        kept: &mut T::KeptPair,
    ) -> BearingState<T> {
        let zero = T::splat(0.0);
        let (x, v) = self.drift(s.x, s.v, h);
        let band = self.band_at(x, s.x, s.band, kept);
        let (f_h, v) = self.kick(v, band, p_2, h, false);
        let into_stop = (x.le(zero) & v.lt(zero)) | (x.ge(self.bearing_travel) & v.gt(zero));
        let f_b = T::splat(0.5) * (band.0 + band.1) + f_h;
        BearingState {
            x,
            v: T::select(into_stop, zero, v),
            f_b,
            band,
        }
    }

    /// Moreau velocity update over `h` \[s\] with the band `(f_be, f_bc)`: `(f_h, v)`. If a
    /// hysteresis force inside the band can stop the bearing, it stops exactly; else the band
    /// edge acts against the motion.
    #[inline(always)]
    fn kick(&self, v: T, band: (T, T), p_2: T, h: T, implicit: bool) -> (T, T) {
        let half = T::splat(0.5);
        let (mean, half_band) = (half * (band.0 + band.1), half * (band.0 - band.1));
        let explicit_damping = if implicit {
            T::splat(0.0)
        } else {
            self.bearing_damping * v
        };
        let impulse =
            self.bearing_mass * v + h * (self.piston_area * p_2 - mean - explicit_damping);
        let held = impulse.abs().le(h * half_band);
        let f_h = half_band.copysign(impulse);
        let v = if implicit {
            (impulse - h * f_h) / (self.bearing_mass + h * self.bearing_damping)
        } else {
            (impulse - h * f_h) * self.inv_mass
        };
        (
            T::select(held, impulse / h, f_h),
            T::select(held, T::splat(0.0), v),
        )
    }

    /// Position over `h` \[s\] at velocity `v`, inelastic stops at 0 and `x_c1,max`.
    #[inline(always)]
    fn drift(&self, x: T, v: T, h: T) -> (T, T) {
        let zero = T::splat(0.0);
        let x = x + h * v;
        let below = x.lt(zero);
        let above = x.gt(self.bearing_travel);
        (
            T::select(below, zero, T::select(above, self.bearing_travel, x)),
            T::select(below, v.max(zero), T::select(above, v.min(zero), v)),
        )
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
            let mid = step(&a, rest, 0.5 * (e + c) / area, 1e-5, &mut ());
            assert_eq!((mid.x, mid.v), (x, 0.0));
            assert!((mid.f_b - 0.5 * (e + c)).abs() < 1e-9);
            let out = step(&a, rest, 1.1 * e / area, 1e-5, &mut ());
            assert!(out.v > 0.0 && (out.f_b - a.belleville(out.x).0).abs() < 1e-9);
            let back = step(&a, rest, 0.9 * c / area, 1e-5, &mut ());
            assert!(back.v < 0.0 && (back.f_b - a.belleville(back.x).1).abs() < 1e-9);
        }
    }
}
