//! Compliant driveline and vehicle load (docs/MODEL.md eqs. 30-31).
//!
//! ```text
//! J_e ·ω̇_e  = T_e − T_c
//! J_c2·ω̇_c2 = T_c − T_cg,            T_cg = k_cg·θ_cg + b_cg·(ω_c2 − ω_g),  θ̇_cg = ω_c2 − ω_g
//! J_g ·ω̇_g  = T_cg − b_g·ω_g − T_gw/r_g, T_gw = k_gw·θ_gw + b_gw·(ω_g/r_g − ω_w), θ̇_gw = ω_g/r_g − ω_w
//! J_w ·ω̇_w  = T_gw − T_r
//! ```
//! `r_g` is the gear ratio times the final drive, `J_w = m·r_w² + J_wheels`, and the road load
//! `T_r = r_w·(m·g·(f_r·cos α·sat(v/0.1 m/s) + sin α) + ½·ρ_air·C_dA·v·|v|)`, `v = r_w·ω_w`
//! (the rolling term is saturated linearly below 0.1 m/s so that it vanishes at rest).
//!
//! Scheme: [`Driveline::step`] is semi-implicit (symplectic) Euler: speeds from the torques
//! of the current state, the clutch torque solved implicitly ([`super::friction`]), then
//! twists from the new speeds; [`Driveline::step_adjoint`] is the reverse, and the plant runs
//! one then the other over half sub-steps (Störmer-Verlet). The fastest mode (disc on the main
//! shaft, ≈ 450 rad/s) spans ≈ 560 default sub-steps.

use super::friction::Friction;
use crate::declare::{parameters, range};
use crate::numeric::{gather_fields, Real};
use serde::{Deserialize, Serialize};

/// Standard gravity \[m/s²\] (L).
pub const GRAVITY: f64 = 9.80665;

parameters! {
    /// Driveline and vehicle.
    pub struct DrivelineParams {
        /// `J_e` \[kg m²\], engine and flywheel. Default 0.2 (S).
        engine_inertia: f64 = 0.2, "S",
            range(0.02, 1e3, "kg m²", "default 0.2; up to a dynamometer's 1000 kg m²");
        /// `J_c2` \[kg m²\], clutch disc. Default 0.01 (S).
        disc_inertia: f64 = 0.01, "S",
            range(1e-3, 1.0, "kg m²", "default 0.01");
        /// `J_g` \[kg m²\], gearbox, at its input shaft. Default 0.02 (R).
        gearbox_inertia: f64 = 0.02, "R",
            range(1e-3, 1.0, "kg m²", "default 0.02");
        /// `b_g` \[N m s/rad\], gearbox viscous loss at its input shaft. Default 0.01 (R).
        gearbox_damping: f64 = 0.01, "R",
            range(0.0, 10.0, "N m s/rad", "default 0.01");
        /// `k_cg` \[N m/rad\], main shaft (torsional damper) stiffness. Default 2000 (S).
        main_shaft_stiffness: f64 = 2000.0, "S",
            range(100.0, 1e6, "N m/rad", "default 2000");
        /// `b_cg` \[N m s/rad\], main shaft damping. Default 35 (S).
        main_shaft_damping: f64 = 35.0, "S",
            range(0.0, 1e4, "N m s/rad", "default 35");
        /// `k_gw` \[N m/rad\], drive shaft stiffness (at the wheel). Default 15e3 (R).
        drive_shaft_stiffness: f64 = 15e3, "R",
            range(1e3, 1e7, "N m/rad", "default 15e3");
        /// `b_gw` \[N m s/rad\], drive shaft damping. Default 50 (R).
        drive_shaft_damping: f64 = 50.0, "R",
            range(0.0, 1e4, "N m s/rad", "default 50");
        /// Gear ratios \[-\], first gear first. Default 3.9 / 2.2 / 1.4 / 1.03 / 0.8 (R).
        gear_ratios: Vec<f64> = vec![3.9, 2.2, 1.4, 1.03, 0.8], "R",
            range(0.2, 20.0, "-", "default 3.9 … 0.8; truck crawler gears ≤ 15");
        /// Final drive ratio \[-\]. Default 4.0 (R).
        final_drive: f64 = 4.0, "R",
            range(1.0, 15.0, "-", "default 4");
        /// Wheels, axles and brakes \[kg m²\], added to the vehicle's `m·r_w²`. Default 4 (R).
        wheel_inertia: f64 = 4.0, "R",
            range(0.0, 100.0, "kg m²", "default 4");
        /// `r_w` \[m\], tyre rolling radius. Default 0.30 (R).
        tyre_radius: f64 = 0.30, "R",
            range(0.1, 1.0, "m", "default 0.30");
        /// `m` \[kg\], vehicle mass. Default 1300 (R).
        vehicle_mass: f64 = 1300.0, "R",
            range(100.0, 1e5, "kg", "default 1300; up to a 60 t truck and trailer");
        /// `f_r` \[-\], rolling resistance coefficient. Default 0.012 (R).
        rolling_coefficient: f64 = 0.012, "R",
            range(0.0, 0.1, "-", "default 0.012; tyres on asphalt 0.007-0.015");
        /// `C_d·A` \[m²\], aerodynamic drag area. Default 0.65 (R).
        drag_area: f64 = 0.65, "R",
            range(0.0, 20.0, "m²", "default 0.65; trucks ≈ 6");
        /// Air density \[kg/m³\]. Default 1.2 (L).
        air_density: f64 = 1.2, "L",
            range(0.0, 2.0, "kg/m³", "default 1.2; 1.5 at -40 °C");
        /// Road grade \[rad\], positive uphill. Default 0.
        grade: f64 = 0.0, "–",
            range(-0.5, 0.5, "rad", "default 0; roads are steeper than 30 % only off-road");
    }
    relations(s, v) {
        if s.gear_ratios.is_empty() {
            v.fail("gear_ratios", "[]", "needs at least one gear");
        }
    }
}

impl DrivelineParams {
    /// `J_w` [kg m²]: vehicle mass at the tyre radius plus the wheels.
    pub fn wheel_side_inertia(&self) -> f64 {
        self.vehicle_mass * self.tyre_radius * self.tyre_radius + self.wheel_inertia
    }
}

/// Speeds \[rad/s\] and twists \[rad\] of the driveline.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct DrivelineState<T = f64> {
    /// `ω_e`, engine / flywheel.
    pub omega_e: T,
    /// `ω_c2`, clutch disc.
    pub omega_c2: T,
    /// `ω_g`, gearbox input.
    pub omega_g: T,
    /// `ω_w`, wheel.
    pub omega_w: T,
    /// `θ_cg`, main-shaft twist.
    pub theta_cg: T,
    /// `θ_gw`, drive-shaft twist (at the wheel).
    pub theta_gw: T,
}
gather_fields!(DrivelineState {
    omega_e,
    omega_c2,
    omega_g,
    omega_w,
    theta_cg,
    theta_gw,
});

/// Energy flows integrated over the simulation \[J\] (for the energy balance and the metrics).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EnergyLedger<T = f64> {
    /// `∫ T_e·ω_e dt`, engine work.
    pub engine_work: T,
    /// `∫ T_c·ω_rel dt`, dissipated in the clutch.
    pub friction_loss: T,
    /// `∫` viscous losses of the shafts and the gearbox.
    pub damping_loss: T,
    /// `∫ T_r·ω_w dt`, work against the road load.
    pub road_work: T,
}
gather_fields!(EnergyLedger {
    engine_work,
    friction_loss,
    damping_loss,
    road_work,
});

/// The driveline with its derived constants, of one env (`T = f64`) or of a lane group.
#[derive(Debug, Clone, PartialEq)]
pub struct Driveline<T = f64> {
    j_e: T,
    j_c2: T,
    j_g: T,
    j_w: T,
    /// Reciprocals of the inertias and of `r_g` (the step multiplies; divisions are slow).
    inv_j_e: T,
    inv_j_c2: T,
    inv_j_g: T,
    inv_j_w: T,
    inv_ratio: T,
    b_g: T,
    k_cg: T,
    b_cg: T,
    k_gw: T,
    b_gw: T,
    /// `r_g` \[-\].
    ratio: T,
    tyre_radius: T,
    rolling_force: T,
    grade_force: T,
    drag_coefficient: T,
}
gather_fields!(Driveline {
    j_e,
    j_c2,
    j_g,
    j_w,
    inv_j_e,
    inv_j_c2,
    inv_j_g,
    inv_j_w,
    inv_ratio,
    b_g,
    k_cg,
    b_cg,
    k_gw,
    b_gw,
    ratio,
    tyre_radius,
    rolling_force,
    grade_force,
    drag_coefficient
});

impl Driveline {
    /// Derived constants of `d` in the gear of overall ratio `ratio` (gear times final drive,
    /// `Params::overall_ratio`).
    pub fn new(d: &DrivelineParams, ratio: f64) -> Self {
        let weight = d.vehicle_mass * GRAVITY;
        Self {
            j_e: d.engine_inertia,
            j_c2: d.disc_inertia,
            j_g: d.gearbox_inertia,
            j_w: d.wheel_side_inertia(),
            inv_j_e: 1.0 / d.engine_inertia,
            inv_j_c2: 1.0 / d.disc_inertia,
            inv_j_g: 1.0 / d.gearbox_inertia,
            inv_j_w: 1.0 / d.wheel_side_inertia(),
            inv_ratio: 1.0 / ratio,
            b_g: d.gearbox_damping,
            k_cg: d.main_shaft_stiffness,
            b_cg: d.main_shaft_damping,
            k_gw: d.drive_shaft_stiffness,
            b_gw: d.drive_shaft_damping,
            ratio,
            tyre_radius: d.tyre_radius,
            rolling_force: weight * d.rolling_coefficient * d.grade.cos(),
            grade_force: weight * d.grade.sin(),
            drag_coefficient: 0.5 * d.air_density * d.drag_area,
        }
    }

    /// `r_g` \[-\], gear ratio times final drive.
    pub fn ratio(&self) -> f64 {
        self.ratio
    }

    /// Kinetic energy of all inertias plus elastic energy of both shafts \[J\].
    pub fn mechanical_energy(&self, s: &DrivelineState) -> f64 {
        0.5 * (self.j_e * s.omega_e * s.omega_e
            + self.j_c2 * s.omega_c2 * s.omega_c2
            + self.j_g * s.omega_g * s.omega_g
            + self.j_w * s.omega_w * s.omega_w
            + self.k_cg * s.theta_cg * s.theta_cg
            + self.k_gw * s.theta_gw * s.theta_gw)
    }

    /// Coasting state with the clutch open: the disc, gearbox and wheel decelerate together
    /// under the road load, each shaft twisted by the torque that this takes (no transient).
    pub fn coasting(&self, omega_e: f64, omega_c2: f64) -> DrivelineState {
        let omega_w = omega_c2 / self.ratio;
        let j_total = self.j_w + (self.j_g + self.j_c2) * self.ratio * self.ratio;
        let alpha_w = -(self.road_torque(omega_w) + self.ratio * self.b_g * omega_c2) / j_total;
        let alpha_g = self.ratio * alpha_w;
        let t_cg = -self.j_c2 * alpha_g;
        let t_gw = self.road_torque(omega_w) + self.j_w * alpha_w;
        DrivelineState {
            omega_e,
            omega_c2,
            omega_g: omega_c2,
            omega_w,
            theta_cg: t_cg / self.k_cg,
            theta_gw: t_gw / self.k_gw,
        }
    }
}

impl<T: Real> Driveline<T> {
    /// Road load torque `T_r` \[N m\] at wheel speed `ω_w`.
    #[inline(always)]
    pub fn road_torque(&self, omega_w: T) -> T {
        let v = self.tyre_radius * omega_w;
        let rolling = self.rolling_force * (v / T::splat(0.1)).clamp(T::splat(-1.0), T::splat(1.0));
        self.tyre_radius * (rolling + self.grade_force + self.drag_coefficient * v * v.abs())
    }

    /// Main-shaft and drive-shaft torques `(T_cg, T_gw)` \[N m\].
    #[inline(always)]
    pub fn shaft_torques(&self, s: &DrivelineState<T>) -> (T, T) {
        let t_cg = self.k_cg * s.theta_cg + self.b_cg * (s.omega_c2 - s.omega_g);
        let t_gw = self.k_gw * s.theta_gw + self.b_gw * (s.omega_g * self.inv_ratio - s.omega_w);
        (t_cg, t_gw)
    }

    /// One sub-step of `h` \[s\] with engine torque `T_e` \[N m\] and clamp load `n_c` \[N\]:
    /// speeds (clutch torque implicit), then twists with the new speeds; returns `T_c` \[N m\].
    #[inline(always)]
    pub fn step(
        &self,
        s: &mut DrivelineState<T>,
        engine_torque: T,
        n_c: T,
        friction: &Friction<T>,
        h: T,
        ledger: &mut EnergyLedger<T>,
    ) -> T {
        let old = *s;
        let (t_c, t_r) = self.kick(s, engine_torque, n_c, friction, h);
        self.drift(s, h);
        self.book(&old, s, engine_torque, (t_c, t_r), h, ledger);
        t_c
    }

    /// The adjoint of [`Driveline::step`]: twists with the old speeds, then speeds under the
    /// torques of the new twists (clutch torque implicit; returned). `step` over `h/2`
    /// followed by `step_adjoint` over `h/2` is one Störmer-Verlet step (second order).
    #[inline(always)]
    pub fn step_adjoint(
        &self,
        s: &mut DrivelineState<T>,
        engine_torque: T,
        n_c: T,
        friction: &Friction<T>,
        h: T,
        ledger: &mut EnergyLedger<T>,
    ) -> T {
        let old = *s;
        self.drift(s, h);
        let (t_c, t_r) = self.kick(s, engine_torque, n_c, friction, h);
        self.book(&old, s, engine_torque, (t_c, t_r), h, ledger);
        t_c
    }

    /// Speeds over `h` under the torques of the current state; returns the clutch and road
    /// torques `(T_c, T_r)` \[N m\] it applied.
    #[inline(always)]
    fn kick(
        &self,
        s: &mut DrivelineState<T>,
        engine_torque: T,
        n_c: T,
        friction: &Friction<T>,
        h: T,
    ) -> (T, T) {
        let (t_cg, t_gw) = self.shaft_torques(s);
        let t_r = self.road_torque(s.omega_w);
        // Flywheel and disc without friction, then the implicit friction solve on their slip.
        let omega_e_free = s.omega_e + h * engine_torque * self.inv_j_e;
        let omega_c2_free = s.omega_c2 - h * t_cg * self.inv_j_c2;
        let g = h * (self.inv_j_e + self.inv_j_c2);
        let t_c = friction.solve(omega_e_free - omega_c2_free, g, n_c, engine_torque);
        s.omega_e = omega_e_free - h * t_c * self.inv_j_e;
        s.omega_c2 = omega_c2_free + h * t_c * self.inv_j_c2;
        s.omega_g += h * (t_cg - self.b_g * s.omega_g - t_gw * self.inv_ratio) * self.inv_j_g;
        s.omega_w += h * (t_gw - t_r) * self.inv_j_w;
        (t_c, t_r)
    }

    /// Twists over `h` with the current speeds.
    #[inline(always)]
    fn drift(&self, s: &mut DrivelineState<T>, h: T) {
        s.theta_cg += h * (s.omega_c2 - s.omega_g);
        s.theta_gw += h * (s.omega_g * self.inv_ratio - s.omega_w);
    }

    /// Books the work and losses of a step from `old` to `new` with the clutch and road
    /// torques `(T_c, T_r)` it applied: torques of the step times
    /// the mean speeds (consistent with the update to first order; the energy-balance test
    /// bounds the residual).
    #[inline(always)]
    fn book(
        &self,
        old: &DrivelineState<T>,
        new: &DrivelineState<T>,
        engine_torque: T,
        (t_c, t_r): (T, T),
        h: T,
        ledger: &mut EnergyLedger<T>,
    ) {
        let mean = |a: T, b: T| T::splat(0.5) * (a + b);
        let slip = mean(old.omega_e - old.omega_c2, new.omega_e - new.omega_c2);
        let d_cg = mean(old.omega_c2 - old.omega_g, new.omega_c2 - new.omega_g);
        let d_gw = mean(
            old.omega_g * self.inv_ratio - old.omega_w,
            new.omega_g * self.inv_ratio - new.omega_w,
        );
        ledger.engine_work += h * engine_torque * mean(old.omega_e, new.omega_e);
        ledger.friction_loss += h * t_c * slip;
        ledger.damping_loss += h
            * (self.b_cg * (old.omega_c2 - old.omega_g) * d_cg
                + self.b_gw * (old.omega_g * self.inv_ratio - old.omega_w) * d_gw
                + self.b_g * old.omega_g * mean(old.omega_g, new.omega_g));
        ledger.road_work += h * t_r * mean(old.omega_w, new.omega_w);
    }
}
