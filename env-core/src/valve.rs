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

use crate::params::{FluidParams, ValveParams};

/// Spool position and velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpoolState {
    /// `x_v` \[m\], positive towards the fill side.
    pub x: f64,
    /// `ẋ_v` \[m/s\].
    pub v: f64,
}

/// The valve with its derived constants.
#[derive(Debug, Clone, PartialEq)]
pub struct Valve {
    p: ValveParams,
    /// `C_d·sqrt(2/ρ)` [m^1.5/kg^0.5]: orifice flow per unit area and unit `sqrt(Pa)`.
    flow_gain: f64,
    /// `1/sqrt(Δp_tr)`.
    inv_sqrt_laminar: f64,
    /// `sqrt(Δp_tr)` \[sqrt(Pa)\].
    sqrt_laminar: f64,
    /// `1/m_v` \[1/kg\].
    inv_spool_mass: f64,
}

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
#[inline]
pub fn solve_orifice(k: f64, d: f64, z: f64, laminar_pressure: f64, sqrt_laminar: f64) -> f64 {
    if k <= 0.0 {
        return 0.0;
    }
    let q_lam = k * d / (sqrt_laminar + k * z);
    if (d - z * q_lam).abs() <= laminar_pressure {
        return q_lam;
    }
    let k2 = k * k;
    let ad = d.abs();
    let q = 2.0 * k2 * ad / (k2 * z + (k2 * k2 * z * z + 4.0 * k2 * ad).sqrt());
    d.signum() * q
}

impl Valve {
    /// Derived constants.
    pub fn new(p: &ValveParams, fluid: &FluidParams) -> Self {
        Self {
            p: p.clone(),
            flow_gain: p.discharge_coefficient * (2.0 / fluid.density).sqrt(),
            inv_sqrt_laminar: 1.0 / p.laminar_pressure.sqrt(),
            sqrt_laminar: p.laminar_pressure.sqrt(),
            inv_spool_mass: 1.0 / p.spool_mass,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &ValveParams {
        &self.p
    }

    /// Open areas `(A_f, A_d)` \[m²\] of the fill and dump ports at spool position `x_v`.
    #[inline]
    pub fn areas(&self, x_v: f64) -> (f64, f64) {
        let p = &self.p;
        let fill = (p.area_gradient * (x_v - p.fill_overlap)).clamp(0.0, p.port_area_max);
        let dump = (p.area_gradient * (p.dump_overlap - x_v)).clamp(0.0, p.port_area_max);
        (fill, dump)
    }

    /// Flow force `f_flow` \[N\] on the spool; it acts to close the open port.
    #[inline]
    pub fn flow_force(&self, x_v: f64, p_1: f64) -> f64 {
        let (fill, dump) = self.areas(x_v);
        let c = self.p.flow_force_coefficient;
        c * fill * (self.p.supply_pressure - p_1) - c * dump * (p_1 - self.p.tank_pressure)
    }

    /// Orifice flow `q_1` \[m³/s\] into the line at inlet pressure `p_1` (explicit form of eq. 7).
    pub fn inlet_flow(&self, x_v: f64, p_1: f64) -> f64 {
        let (fill, dump) = self.areas(x_v);
        let tr = self.p.laminar_pressure;
        self.flow_gain
            * (fill * regularised_sqrt(self.p.supply_pressure - p_1, tr)
                - dump * regularised_sqrt(p_1 - self.p.tank_pressure, tr))
    }

    /// Orifice flow `q_1` when the inlet pressure responds to it as `p_1 = p_free + z·q_1`
    /// (the line over one sub-step): implicit, so the stiff orifice-line loop cannot ring.
    #[inline(always)]
    pub fn inlet_flow_implicit(&self, x_v: f64, p_free: f64, z: f64) -> f64 {
        let (fill, dump) = self.areas(x_v);
        let (port, source) = if fill > 0.0 {
            (fill, self.p.supply_pressure)
        } else if dump > 0.0 {
            (dump, self.p.tank_pressure)
        } else {
            return 0.0;
        };
        let (tr, sqrt_tr) = (self.p.laminar_pressure, self.sqrt_laminar);
        solve_orifice(self.flow_gain * port, source - p_free, z, tr, sqrt_tr)
    }

    /// Semi-implicit Euler step (the first half of Störmer-Verlet) of the spool over `h` \[s\]
    /// under magnet force `f_m` \[N\] and inlet pressure `p_1` \[Pa\], with inelastic end stops
    /// at `±x_v,max`.
    #[inline]
    pub fn step_spool(&self, s: SpoolState, f_m: f64, p_1: f64, h: f64) -> SpoolState {
        let p = &self.p;
        let force = f_m - p.spring_rate * s.x - p.preload - self.flow_force(s.x, p_1);
        let mut v = (p.spool_mass * s.v + h * force) / (p.spool_mass + h * p.damping);
        let mut x = s.x + h * v;
        if x > p.stroke {
            x = p.stroke;
            v = v.min(0.0);
        } else if x < -p.stroke {
            x = -p.stroke;
            v = v.max(0.0);
        }
        SpoolState { x, v }
    }

    /// Position over `h` \[s\] with the velocity held, inelastic end stops. This followed by
    /// [`Valve::kick_spool`] is the adjoint of [`Valve::step_spool`]: `step_spool` over `h/2`
    /// then the two over `h/2` is the Störmer-Verlet step of the spool.
    #[inline]
    pub fn drift_spool(&self, s: SpoolState, h: f64) -> SpoolState {
        let stroke = self.p.stroke;
        let (mut x, mut v) = (s.x + h * s.v, s.v);
        if x > stroke {
            x = stroke;
            v = v.min(0.0);
        } else if x < -stroke {
            x = -stroke;
            v = v.max(0.0);
        }
        SpoolState { x, v }
    }

    /// Velocity over `h` \[s\] under the force at the current position, damping explicit; a
    /// stop holds the spool (no velocity into it).
    #[inline]
    pub fn kick_spool(&self, s: SpoolState, f_m: f64, p_1: f64, h: f64) -> SpoolState {
        let p = &self.p;
        let (x, v) = (s.x, s.v);
        let force = f_m - p.spring_rate * x - p.preload - self.flow_force(x, p_1) - p.damping * v;
        let mut v = v + h * force * self.inv_spool_mass;
        if (x >= p.stroke && v > 0.0) || (x <= -p.stroke && v < 0.0) {
            v = 0.0;
        }
        SpoolState { x, v }
    }

    /// Static spool position (control model, docs/MODEL.md eq. 17): `(K_fc·i_c − F_0)/k_v`.
    pub fn static_position(&self, magnet_force: f64) -> f64 {
        (magnet_force - self.p.preload) / self.p.spring_rate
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
        let p = v.params();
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
