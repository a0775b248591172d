//! Spool valve (docs/MODEL.md eqs. 1-2) and its orifices (eq. 7).
//!
//! The spool is a mass-spring-damper between end stops, driven by the solenoid force and
//! loaded by the Bernoulli flow force of whichever port is open. Its eigenfrequency
//! (≈ 250 Hz, ζ ≈ 0.4) is slow against the sub-step, so it is stepped by Störmer-Verlet:
//! [`Valve::step_spool`] (velocity first, damping implicit, then position) and its adjoint
//! over half sub-steps, with inelastic stops.
//!
//! The orifice law `q = C_d·A·sqrt(2/ρ)·sgn(Δp)·sqrt|Δp|` is regularised by a laminar segment
//! `q = C_d·A·sqrt(2/ρ)·Δp/sqrt(Δp_tr)` for `|Δp| < Δp_tr` (continuous at `Δp_tr`, finite
//! slope at 0). Coupled to the stiff line inlet it is solved implicitly: see
//! [`Valve::inlet_flow_implicit`].

use super::fluid::FluidParams;
use crate::declare::{parameters, range};
use crate::numeric::{gather_fields, Real};

parameters! {
    /// Spool valve: `m_v·ẍ_v = f_m − k_v·x_v − b_v·ẋ_v − F_0 − f_flow`, and its orifices.
    pub struct ValveParams {
        /// `m_v` \[kg\], spool mass. Default 8e-3 (R: ≈250 Hz with `k_v`).
        spool_mass: f64 = 8e-3, "R",
            range(1e-3, 0.1, "kg", "default 8e-3; spools of 2-50 g");
        /// `k_v` \[N/m\], spool spring rate. Default 2e4 (R).
        spring_rate: f64 = 2e4, "R",
            range(2e3, 2e5, "N/m", "default 2e4");
        /// `F_0` \[N\], spring preload towards the dump side. Default 10 (R).
        preload: f64 = 10.0, "R",
            range(-100.0, 100.0, "N", "default 10; below the solenoid's force");
        /// `b_v` \[N s/m\], spool damping. Default 10 (R: ζ ≈ 0.4).
        damping: f64 = 10.0, "R",
            range(0.0, 200.0, "N s/m", "default 10 (ζ ≈ 0.4)");
        /// `x_v,max` \[m\], end stops at `±x_v,max`. Default 0.5e-3 (R).
        stroke: f64 = 0.5e-3, "R",
            range(5e-5, 5e-3, "m", "default 0.5e-3; spool strokes of 0.2-3 mm");
        /// `x_fill` \[m\], overlap on the fill side (the fill port opens for `x_v > x_fill`).
        /// Default 0.1e-3 (R).
        fill_overlap: f64 = 0.1e-3, "R",
            range(-5e-3, 5e-3, "m", "default 0.1e-3; inside the stroke");
        /// `x_dump` \[m\], overlap edge on the dump side (negative; the dump port opens for
        /// `x_v < x_dump`). Default −0.1e-3 (R).
        dump_overlap: f64 = -0.1e-3, "R",
            range(-5e-3, 5e-3, "m", "default -0.1e-3; inside the stroke");
        /// `w` \[m\], area gradient of both ports: `A = w·opening`. Default 4e-3 (R).
        area_gradient: f64 = 4e-3, "R",
            range(4e-4, 4e-2, "m", "default 4e-3; port widths of 1-30 mm");
        /// `A_max` \[m²\], full port area (cap of `A`). Default 2e-6 (R).
        port_area_max: f64 = 2e-6, "R",
            range(2e-7, 2e-5, "m²", "default 2e-6; ports of 0.5-5 mm bore");
        /// `C_d` \[-\], discharge coefficient. Default 0.65 (S).
        discharge_coefficient: f64 = 0.65, "S",
            range(1e-3, 1.0, "-", "default 0.65; an orifice passes at most its ideal flow");
        /// `C_dv` \[-\], flow-force coefficient `2·C_d·cos 69°`. Default 0.466 (L: Merritt's jet angle).
        flow_force_coefficient: f64 = 2.0 * 0.65 * 69f64.to_radians().cos(), "L",
            range(0.0, 2.0, "-", "default 0.466 = 2·C_d·cos 69°, at most 2");
        /// `p_s` \[Pa\], supply pressure (gauge). Default 45e5 (S: AMT units run 40-55 bar).
        supply_pressure: f64 = 45e5, "S",
            range(1e5, 5e7, "Pa", "default 45e5; AMT units run 40-55 bar, hydraulics at most 500 bar");
        /// `p_0` \[Pa\], tank pressure (gauge). Default 0 (S).
        tank_pressure: f64 = 0.0, "S",
            range(-1e5, 1e6, "Pa", "default 0 (gauge); not below vacuum");
        /// `Δp_tr` \[Pa\], regularisation of `sqrt|Δp|`: below it the orifice law is laminar,
        /// `q = C_d·A·sqrt(2/ρ)·Δp/sqrt(Δp_tr)`, which meets the turbulent law at `Δp_tr` with a
        /// finite slope. Default 1e4 (R: 0.1 bar, below every pressure drop of interest).
        laminar_pressure: f64 = 1e4, "R",
            range(1e2, 1e6, "Pa", "default 1e4; below every pressure drop of interest");
    }
    relations(s, v) {
        if s.dump_overlap > s.fill_overlap {
            v.broken(
                "dump_overlap",
                s.dump_overlap,
                format!(
                    "dead zone inverted: must not exceed fill_overlap = {}",
                    s.fill_overlap
                ),
            );
        }
        if s.fill_overlap >= s.stroke || s.dump_overlap <= -s.stroke {
            v.broken(
                "fill_overlap",
                format!("[{}, {}]", s.dump_overlap, s.fill_overlap),
                format!("dead zone must lie inside the stroke ±{}", s.stroke),
            );
        }
        if s.supply_pressure <= s.tank_pressure {
            v.broken("supply_pressure", s.supply_pressure, "must exceed tank_pressure");
        }
    }
}

/// Spool position and velocity.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SpoolState<T = f64> {
    /// `x_v` \[m\], positive towards the fill side.
    pub x: T,
    /// `ẋ_v` \[m/s\].
    pub v: T,
}
gather_fields!(SpoolState { x, v });

/// The valve with its derived constants, of one env (`T = f64`) or of a lane group.
#[derive(Debug, Clone, PartialEq)]
pub struct Valve<T = f64> {
    /// `k_x` \[m²/m\], port area per unit of spool travel past the overlap.
    area_gradient: T,
    /// Overlap of the fill port \[m\].
    fill_overlap: T,
    /// Overlap of the dump port \[m\] (negative: towards −x).
    dump_overlap: T,
    /// Largest port area \[m²\].
    port_area_max: T,
    /// Flow-force coefficient \[N/(m²·Pa)\].
    flow_force_coefficient: T,
    /// `p_s` \[Pa\].
    supply_pressure: T,
    /// `p_0` \[Pa\].
    tank_pressure: T,
    /// `Δp_tr` \[Pa\].
    laminar_pressure: T,
    /// `k_v` \[N/m\].
    spring_rate: T,
    /// `F_0` \[N\].
    preload: T,
    /// `m_v` \[kg\].
    spool_mass: T,
    /// `b_v` \[N s/m\].
    damping: T,
    /// `x_v,max` \[m\].
    stroke: T,
    /// `C_d·sqrt(2/ρ)` [m^1.5/kg^0.5]: orifice flow per unit area and unit `sqrt(Pa)`.
    flow_gain: T,
    /// `1/sqrt(Δp_tr)`.
    inv_sqrt_laminar: T,
    /// `sqrt(Δp_tr)` \[sqrt(Pa)\].
    sqrt_laminar: T,
    /// `1/m_v` \[1/kg\].
    inv_spool_mass: T,
}
gather_fields!(Valve {
    area_gradient,
    fill_overlap,
    dump_overlap,
    port_area_max,
    flow_force_coefficient,
    supply_pressure,
    tank_pressure,
    laminar_pressure,
    spring_rate,
    preload,
    spool_mass,
    damping,
    stroke,
    flow_gain,
    inv_sqrt_laminar,
    sqrt_laminar,
    inv_spool_mass,
});

/// Regularised square-root law `φ(Δp)` [sqrt(Pa)]: `sgn·sqrt|Δp|` above `Δp_tr`, linear below.
#[inline]
pub fn regularised_sqrt(dp: f64, laminar_pressure: f64) -> f64 {
    if dp.abs() >= laminar_pressure {
        dp.signum() * dp.abs().sqrt()
    } else {
        dp / laminar_pressure.sqrt()
    }
}

/// Solves `q = k·φ(d − z·q)` for `q` (`k ≥ 0`, `z ≥ 0`, `φ` = [`regularised_sqrt`] with
/// `Δp_tr` = `laminar_pressure` and `sqrt_laminar` = `sqrt(Δp_tr)`).
///
/// The right side falls in `q` and the left rises, so the root is unique; each branch of `φ`
/// gives it in closed form (the turbulent branch is a quadratic, written without cancellation).
/// Both branches are computed and the one that holds is selected (lanes).
#[inline(always)]
pub fn solve_orifice<T: Real>(k: T, d: T, z: T, laminar_pressure: T, sqrt_laminar: T) -> T {
    let zero = T::splat(0.0);
    let q_lam = k * d / (sqrt_laminar + k * z);
    let laminar = (d - z * q_lam).abs().le(laminar_pressure);
    let k2 = k * k;
    let ad = d.abs();
    let q = T::splat(2.0) * k2 * ad / (k2 * z + (k2 * k2 * z * z + T::splat(4.0) * k2 * ad).sqrt());
    let q_turb = d.signum() * q;
    T::select(k.le(zero), zero, T::select(laminar, q_lam, q_turb))
}

impl Valve {
    /// Derived constants.
    pub fn new(p: &ValveParams, fluid: &FluidParams) -> Self {
        Self {
            area_gradient: p.area_gradient,
            fill_overlap: p.fill_overlap,
            dump_overlap: p.dump_overlap,
            port_area_max: p.port_area_max,
            flow_force_coefficient: p.flow_force_coefficient,
            supply_pressure: p.supply_pressure,
            tank_pressure: p.tank_pressure,
            laminar_pressure: p.laminar_pressure,
            spring_rate: p.spring_rate,
            preload: p.preload,
            spool_mass: p.spool_mass,
            damping: p.damping,
            stroke: p.stroke,
            flow_gain: p.discharge_coefficient * (2.0 / fluid.density).sqrt(),
            inv_sqrt_laminar: 1.0 / p.laminar_pressure.sqrt(),
            sqrt_laminar: p.laminar_pressure.sqrt(),
            inv_spool_mass: 1.0 / p.spool_mass,
        }
    }

    /// Orifice flow `q_1` \[m³/s\] into the line at inlet pressure `p_1` (explicit form of eq. 7).
    pub fn inlet_flow(&self, x_v: f64, p_1: f64) -> f64 {
        let (fill, dump) = self.areas(x_v);
        let tr = self.laminar_pressure;
        self.flow_gain
            * (fill * regularised_sqrt(self.supply_pressure - p_1, tr)
                - dump * regularised_sqrt(p_1 - self.tank_pressure, tr))
    }

    /// Static spool position (control model, docs/MODEL.md eq. 17): `(K_fc·i_c − F_0)/k_v`.
    pub fn static_position(&self, magnet_force: f64) -> f64 {
        (magnet_force - self.preload) / self.spring_rate
    }

    /// `1/sqrt(Δp_tr)`, the laminar slope factor of [`regularised_sqrt`].
    pub fn inv_sqrt_laminar(&self) -> f64 {
        self.inv_sqrt_laminar
    }

    /// `C_d·sqrt(2/ρ)`.
    pub fn flow_gain(&self) -> f64 {
        self.flow_gain
    }
}

impl<T: Real> Valve<T> {
    /// Open areas `(A_f, A_d)` \[m²\] of the fill and dump ports at spool position `x_v`.
    #[inline(always)]
    pub fn areas(&self, x_v: T) -> (T, T) {
        let zero = T::splat(0.0);
        let fill = (self.area_gradient * (x_v - self.fill_overlap)).clamp(zero, self.port_area_max);
        let dump = (self.area_gradient * (self.dump_overlap - x_v)).clamp(zero, self.port_area_max);
        (fill, dump)
    }

    /// Flow force `f_flow` \[N\] on the spool; it acts to close the open port.
    #[inline(always)]
    pub fn flow_force(&self, x_v: T, p_1: T) -> T {
        let (fill, dump) = self.areas(x_v);
        let c = self.flow_force_coefficient;
        c * fill * (self.supply_pressure - p_1) - c * dump * (p_1 - self.tank_pressure)
    }

    /// Orifice flow `q_1` when the inlet pressure responds to it as `p_1 = p_free + z·q_1`
    /// (the line over one sub-step): implicit, so the stiff orifice-line loop cannot ring.
    #[inline(always)]
    pub fn inlet_flow_implicit(&self, x_v: T, p_free: T, z: T) -> T {
        let zero = T::splat(0.0);
        let (fill, dump) = self.areas(x_v);
        let filling = fill.gt(zero);
        let port = T::select(filling, fill, dump);
        let source = T::select(filling, self.supply_pressure, self.tank_pressure);
        let (tr, sqrt_tr) = (self.laminar_pressure, self.sqrt_laminar);
        let q = solve_orifice(self.flow_gain * port, source - p_free, z, tr, sqrt_tr);
        T::select(filling | dump.gt(zero), q, zero)
    }

    /// Inelastic end stops at `±x_v,max`: the position held at the stop, no velocity into it.
    #[inline(always)]
    fn stops(&self, x: T, v: T) -> SpoolState<T> {
        let zero = T::splat(0.0);
        let above = x.gt(self.stroke);
        let below = x.lt(-self.stroke);
        SpoolState {
            x: T::select(above, self.stroke, T::select(below, -self.stroke, x)),
            v: T::select(above, v.min(zero), T::select(below, v.max(zero), v)),
        }
    }

    /// Semi-implicit Euler step (the first half of Störmer-Verlet) of the spool over `h` \[s\]
    /// under magnet force `f_m` \[N\] and inlet pressure `p_1` \[Pa\], with inelastic end stops
    /// at `±x_v,max`.
    #[inline(always)]
    pub fn step_spool(&self, s: SpoolState<T>, f_m: T, p_1: T, h: T) -> SpoolState<T> {
        let force = f_m - self.spring_rate * s.x - self.preload - self.flow_force(s.x, p_1);
        let v = (self.spool_mass * s.v + h * force) / (self.spool_mass + h * self.damping);
        self.stops(s.x + h * v, v)
    }

    /// Position over `h` \[s\] with the velocity held, inelastic end stops. This followed by
    /// [`Valve::kick_spool`] is the adjoint of [`Valve::step_spool`]: `step_spool` over `h/2`
    /// then the two over `h/2` is the Störmer-Verlet step of the spool.
    #[inline(always)]
    pub fn drift_spool(&self, s: SpoolState<T>, h: T) -> SpoolState<T> {
        self.stops(s.x + h * s.v, s.v)
    }

    /// Velocity over `h` \[s\] under the force at the current position, damping explicit; a
    /// stop holds the spool (no velocity into it).
    #[inline(always)]
    pub fn kick_spool(&self, s: SpoolState<T>, f_m: T, p_1: T, h: T) -> SpoolState<T> {
        let zero = T::splat(0.0);
        let (x, v) = (s.x, s.v);
        let force =
            f_m - self.spring_rate * x - self.preload - self.flow_force(x, p_1) - self.damping * v;
        let v = v + h * force * self.inv_spool_mass;
        let into_stop = (x.ge(self.stroke) & v.gt(zero)) | (x.le(-self.stroke) & v.lt(zero));
        SpoolState {
            x,
            v: T::select(into_stop, zero, v),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn valve() -> Valve {
        Valve::new(&ValveParams::default(), &FluidParams::default())
    }

    #[test]
    fn implicit_solution_satisfies_law() {
        let tr = 1e4;
        for &(k, d, z) in &[
            (1e-7, 45e5, 1e10),
            (1e-7, 45e5, 0.0),
            (1e-7, -3e5, 1e11),
            (1e-8, 5e3, 1e12),
            (1e-7, 1e3, 1e9),
        ] {
            let q = solve_orifice(k, d, z, tr, tr.sqrt());
            let rhs = k * regularised_sqrt(d - z * q, tr);
            assert!(
                (q - rhs).abs() <= 1e-12 * q.abs().max(1e-12),
                "k={k} d={d} z={z}: {q} vs {rhs}"
            );
        }
    }

    #[test]
    fn dead_zone_has_no_flow_and_ports_close_with_flow_force() {
        let v = valve();
        assert_eq!(v.inlet_flow(0.0, 20e5), 0.0);
        assert!(v.inlet_flow(0.3e-3, 20e5) > 0.0);
        assert!(v.inlet_flow(-0.3e-3, 20e5) < 0.0);
        // Flow force pushes towards the centre on both sides.
        assert!(v.flow_force(0.3e-3, 20e5) > 0.0);
        assert!(v.flow_force(-0.3e-3, 20e5) < 0.0);
        let p = ValveParams::default();
        assert!((v.static_position(0.0) + p.preload / p.spring_rate).abs() < 1e-15);
    }

    #[test]
    fn regularisation_is_continuous() {
        let tr = 1e4;
        let a = regularised_sqrt(tr * (1.0 - 1e-12), tr);
        let b = regularised_sqrt(tr * (1.0 + 1e-12), tr);
        assert!((a - b).abs() < 1e-6);
    }
}
