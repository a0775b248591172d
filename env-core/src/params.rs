//! Physical and numerical parameters of one plant, with units and provenance.
//!
//! Every field documents its symbol in `docs/MODEL.md`, its unit, its default and where the default
//! comes from: **S** read in a public source, **L** textbook value, **R** physically reasoned
//! estimate (kept because the behaviour it yields is sensible; see the consistency tests).
//! Files (TOML or JSON) may give any subset of fields; the rest keep their defaults. Unknown
//! fields are rejected, and [`Params::validate`] reports every bad field with its reason.

use crate::error::{Error, Result, Validator};
use crate::table::Table;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Standard gravity \[m/s²\] (L).
pub const GRAVITY: f64 = 9.80665;

/// Largest number of modes of the fluid line.
pub const MAX_LINE_MODES: usize = 8;

/// All parameters of one plant and its scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// Proportional solenoid (docs/MODEL.md eq. 6).
    pub solenoid: SolenoidParams,
    /// Spool valve and orifices (eqs. 1-2, 7).
    pub valve: ValveParams,
    /// Hydraulic fluid.
    pub fluid: FluidParams,
    /// Fluid line between valve and chamber (eq. 8).
    pub line: LineParams,
    /// Slave chamber, release bearing and Belleville spring (eqs. 9, 10, 12).
    pub actuator: ActuatorParams,
    /// Pressure plate, cushion spring and lining contact (eqs. 11, 13).
    pub plate: PlateParams,
    /// Friction torque (eqs. 14-16), with its speed slope and fade (docs/MODEL.md §6.5).
    pub friction: FrictionParams,
    /// Lining heat: two thermal nodes (docs/MODEL.md §6.5).
    pub thermal: ThermalParams,
    /// Driveline and vehicle (eqs. 30-31).
    pub driveline: DrivelineParams,
    /// Engine (docs/MODEL.md §6): held torque (default, the paper's bench) or the engine map.
    pub engine: EngineParams,
    /// Torque management of the TCU around the engagement (docs/MODEL.md §6; map engine only).
    pub tcu: TorqueManagementParams,
    /// Initial condition and engine torque of the engagement.
    pub scenario: ScenarioParams,
    /// Integration settings.
    pub numerics: NumericsParams,
}

/// Solenoid: `ḟ_m = (K_fc·i_c − f_m)/τ_c`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolenoidParams {
    /// `K_fc` \[N/A\], force constant. Default 13 (R: 0 A puts the spool on its dump stop,
    /// 0.75 A near centre, 1.5 A on its fill stop).
    pub force_constant: f64,
    /// `τ_c` \[s\], time constant of the coil force. Default 5e-3 (R).
    pub time_constant: f64,
    /// `r` \[Ω\], coil resistance (reported, used for the drive voltage). Default 7 (S).
    pub resistance: f64,
    /// Lower end of the current range \[A\]. Default 0 (R).
    pub current_min: f64,
    /// Upper end of the current range \[A\]. Default 1.5 (R).
    pub current_max: f64,
}

impl Default for SolenoidParams {
    fn default() -> Self {
        Self {
            force_constant: 13.0,
            time_constant: 5e-3,
            resistance: 7.0,
            current_min: 0.0,
            current_max: 1.5,
        }
    }
}

/// Spool valve: `m_v·ẍ_v = f_m − k_v·x_v − b_v·ẋ_v − F_0 − f_flow`, and its orifices.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ValveParams {
    /// `m_v` \[kg\], spool mass. Default 8e-3 (R: ≈250 Hz with `k_v`).
    pub spool_mass: f64,
    /// `k_v` \[N/m\], spool spring rate. Default 2e4 (R).
    pub spring_rate: f64,
    /// `F_0` \[N\], spring preload towards the dump side. Default 10 (R).
    pub preload: f64,
    /// `b_v` \[N s/m\], spool damping. Default 10 (R: ζ ≈ 0.4).
    pub damping: f64,
    /// `x_v,max` \[m\], end stops at `±x_v,max`. Default 0.5e-3 (R).
    pub stroke: f64,
    /// `x_fill` \[m\], overlap on the fill side (the fill port opens for `x_v > x_fill`).
    /// Default 0.1e-3 (R).
    pub fill_overlap: f64,
    /// `x_dump` \[m\], overlap edge on the dump side (negative; the dump port opens for
    /// `x_v < x_dump`). Default −0.1e-3 (R).
    pub dump_overlap: f64,
    /// `w` \[m\], area gradient of both ports: `A = w·opening`. Default 4e-3 (R).
    pub area_gradient: f64,
    /// `A_max` \[m²\], full port area (cap of `A`). Default 2e-6 (R).
    pub port_area_max: f64,
    /// `C_d` \[-\], discharge coefficient. Default 0.65 (S).
    pub discharge_coefficient: f64,
    /// `C_dv` \[-\], flow-force coefficient `2·C_d·cos 69°`. Default 0.466 (L: Merritt's jet angle).
    pub flow_force_coefficient: f64,
    /// `p_s` \[Pa\], supply pressure (gauge). Default 45e5 (S: AMT units run 40-55 bar).
    pub supply_pressure: f64,
    /// `p_0` \[Pa\], tank pressure (gauge). Default 0 (S).
    pub tank_pressure: f64,
    /// `Δp_tr` \[Pa\], regularisation of `sqrt|Δp|`: below it the orifice law is laminar,
    /// `q = C_d·A·sqrt(2/ρ)·Δp/sqrt(Δp_tr)`, which meets the turbulent law at `Δp_tr` with a
    /// finite slope. Default 1e4 (R: 0.1 bar, below every pressure drop of interest).
    pub laminar_pressure: f64,
}

impl Default for ValveParams {
    fn default() -> Self {
        let cd = 0.65;
        Self {
            spool_mass: 8e-3,
            spring_rate: 2e4,
            preload: 10.0,
            damping: 10.0,
            stroke: 0.5e-3,
            fill_overlap: 0.1e-3,
            dump_overlap: -0.1e-3,
            area_gradient: 4e-3,
            port_area_max: 2e-6,
            discharge_coefficient: cd,
            flow_force_coefficient: 2.0 * cd * 69f64.to_radians().cos(),
            supply_pressure: 45e5,
            tank_pressure: 0.0,
            laminar_pressure: 1e4,
        }
    }
}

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

/// Hydraulic oil. The viscosity and the bulk moduli are given at 40 °C and taken at the oil's
/// `temperature` ([`FluidParams::viscosity`], [`FluidParams::bulk_modulus_factor`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FluidParams {
    /// Oil temperature \[°C\]. Default 40 (R: a warm transmission; the reference of the
    /// other fields, so that a file without it keeps its plant bit for bit).
    pub temperature: f64,
    /// `ρ` \[kg/m³\], density. Default 860 (R: ATF/hydraulic oil at 40 °C).
    pub density: f64,
    /// `ν_40` \[m²/s\], kinematic viscosity at 40 °C. Default 1.0e-5 (R: 10 cSt, ISO VG 10).
    pub kinematic_viscosity: f64,
    /// `ν_100` \[m²/s\], kinematic viscosity at 100 °C, the second point of the Walther law.
    /// Default 2.7e-6 (R: 2.7 cSt, a VG 10-class mineral fluid of viscosity index ≈ 100).
    pub kinematic_viscosity_100: f64,
    /// `β_e` \[Pa\], effective bulk modulus in the line at 40 °C (hose compliance lowers it).
    /// Default 0.8e9 (R).
    pub line_bulk_modulus: f64,
    /// `β` \[Pa\], bulk modulus in the chamber at 40 °C. Default 1.0e9 (R).
    pub chamber_bulk_modulus: f64,
    /// `k_β` \[1/K\], temperature coefficient of both bulk moduli:
    /// `β(T) = β_40·exp(−k_β·(T − 40 °C))`. Default 5e-3 (L: the logarithm of a mineral oil's
    /// bulk modulus falls linearly with temperature, ≈ 0.4-0.6 % per K, Klaus and O'Brien
    /// 1964; applied to the line's effective modulus as well, whose hose share is taken to
    /// soften alike).
    pub bulk_modulus_temperature_coefficient: f64,
}

impl Default for FluidParams {
    fn default() -> Self {
        Self {
            temperature: REFERENCE_TEMPERATURE,
            density: 860.0,
            kinematic_viscosity: 1.0e-5,
            kinematic_viscosity_100: 2.7e-6,
            line_bulk_modulus: 0.8e9,
            chamber_bulk_modulus: 1.0e9,
            bulk_modulus_temperature_coefficient: 5e-3,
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

/// Fluid line (dissipative modal model, Yang & Tobler 1991).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LineParams {
    /// `l` \[m\], line length. Default 1.0 (R).
    pub length: f64,
    /// `r_0` \[m\], inner radius. Default 2e-3 (R).
    pub inner_radius: f64,
    /// `j` \[-\], number of modes, 1..=8. Default 6 (docs/MODEL.md).
    pub modes: usize,
}

impl Default for LineParams {
    fn default() -> Self {
        Self {
            length: 1.0,
            inner_radius: 2e-3,
            modes: 6,
        }
    }
}

/// Slave chamber, release bearing and Belleville (diaphragm) spring, all at the bearing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ActuatorParams {
    /// `A_c` \[m²\], piston area. Default 7e-4 (R: 30 mm bore).
    pub piston_area: f64,
    /// `V_0` \[m³\], chamber dead volume at `x_c1 = 0`. Default 1e-5 (R).
    pub dead_volume: f64,
    /// `m_c1` \[kg\], moving mass of piston and bearing. Default 0.5 (R).
    pub bearing_mass: f64,
    /// `b_c1` \[N s/m\], bearing damping. Default 100 (R).
    pub bearing_damping: f64,
    /// `x_c1,max` \[m\], bearing travel; end stops at 0 and here. Default 9e-3 (R).
    pub bearing_travel: f64,
    /// `f_be(x_c1)` \[N over m\], Belleville force while the bearing moves in `+x` (opening).
    /// Default: the Almen-László disc-spring shape `x·((h−x)(h−x/2)+t²)` with h = 7.1 mm,
    /// t = 4.3 mm, scaled to a 2.2 kN peak near 5 mm (1.9 kN at 9 mm), sampled every 0.5 mm (R).
    pub belleville_engage: Table,
    /// `f_bc(x_c1)` \[N over m\], Belleville force while the bearing moves in `−x` (closing).
    /// Default 85 % of `f_be` (R).
    pub belleville_disengage: Table,
    /// `c_r` \[-\], lever ratio from bearing force to plate force. Default 4 (R).
    pub lever_ratio: f64,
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

impl Default for ActuatorParams {
    fn default() -> Self {
        let engage = Table::new(belleville_grid(), BELLEVILLE_ENGAGE_N.to_vec());
        Self {
            piston_area: 7e-4,
            dead_volume: 1e-5,
            bearing_mass: 0.5,
            bearing_damping: 100.0,
            bearing_travel: 9e-3,
            belleville_disengage: engage.scaled(0.85),
            belleville_engage: engage,
            lever_ratio: 4.0,
        }
    }
}

/// Pressure plate, cushion (clamp) spring and lining contact.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlateParams {
    /// `m_c2` \[kg\], pressure plate mass. Default 3 (R).
    pub mass: f64,
    /// `b_c2` \[N s/m\], plate damping. Default 1000 (R).
    pub damping: f64,
    /// `x_c2,max` \[m\], lift stop. Default 2e-3 (R).
    pub lift_stop: f64,
    /// `f_cu(x_c2)` \[N over m\], cushion spring pushing the plate closed.
    /// Default `4.5e3 N + 0.5e6 N/m · x_c2` on 0..2 mm (R).
    pub cushion: Table,
    /// `k_1` \[N/m\], lining contact stiffness: `n_c = k_1·(x_kiss − x_c2)` for
    /// `x_c2 < x_kiss`. Default 2e7 (R).
    pub lining_stiffness: f64,
    /// `x_kiss = k_2/k_1` \[m\], travel over which the clamp load builds up. Default 0.7e-3 (docs/MODEL.md).
    pub kiss_travel: f64,
    /// `b_cu` \[N s/m\], damping of the lining contact (the hysteresis of the cushion
    /// segments), acting on the plate only while it touches (`x_c2 < x_kiss`), in addition to
    /// `b_c2`. Default 8e3 (R: ζ ≈ 0.5 at `k_1`, `2·0.5·sqrt(k_1·m_c2)` = 7.7e3; without it the
    /// plate lands at ≈ 0.3 m/s on a contact of ζ ≈ 0.065 and bounces).
    pub contact_damping: f64,
    /// Kiss-point offset from lining wear \[m\]: the lining contact starts at
    /// `x_kiss + offset` instead of `x_kiss` (positive: the plate touches earlier on closing).
    /// Default 0 (R; randomised as `kiss_point_offset`, −0.3 … +0.3 mm). The baselines' nominal
    /// model does not know it.
    pub kiss_point_offset: f64,
}

impl Default for PlateParams {
    fn default() -> Self {
        Self {
            mass: 3.0,
            damping: 1000.0,
            lift_stop: 2e-3,
            cushion: Table::new(vec![0.0, 2e-3], vec![4.5e3, 4.5e3 + 0.5e6 * 2e-3]),
            lining_stiffness: 2e7,
            kiss_travel: 0.7e-3,
            contact_damping: 8e3,
            kiss_point_offset: 0.0,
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

/// Friction torque of the dry clutch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FrictionParams {
    /// `R` \[m\], effective friction radius, both faces (2 × 0.09 m mean radius). Default 0.18 (S).
    pub radius: f64,
    /// `[c_1, c_2, c_3, c_4]`: `μ = c_4·v³ + c_3·v² + c_2·v + c_1` with `v = R·|ω_rel|` \[m/s\]
    /// (capped at `max_sliding_speed`);
    /// units \[-\], \[s/m\], \[s²/m²\], \[s³/m³\]. Default [0.28, 8e-3, −2.4e-4, 2.5e-6]: μ rises
    /// monotonically from 0.28 at rest to 0.37 at 32 m/s (R; a rising μ(v) avoids judder).
    pub coefficients: [f64; 4],
    /// `ω_0` \[rad/s\], half-width of the stick band. Default 1 (R).
    pub stick_speed: f64,
    /// Use the paper's `T_c = sgn(ω_rel)·min(T_e, R·μ·n_c)` cap instead of plain Coulomb
    /// friction. Default false (the cap stops the clutch from ever braking the engine).
    pub paper_torque_cap: bool,
    /// Multiplier on `μ`, for domain randomisation of the lining. Default 1.
    pub scale: f64,
    /// Sliding speed \[m/s\] up to which the polynomial holds; beyond it `μ` keeps its value
    /// there (the default polynomial is fitted over 0-40 m/s and would grow without bound).
    /// Default 40 (R).
    pub max_sliding_speed: f64,
    /// `dμ/dv` \[1/(m/s)\], a slope added to the polynomial, `μ += slope·v` (same `v`, capped
    /// alike). Default 0 (neutral). A negative slope is a glazed or contaminated lining
    /// (−0.002 … 0, L; docs/MODEL.md §6.5): it feeds energy into the driveline's torsional
    /// modes while slipping (judder).
    pub slope: f64,
    /// `T_fade` \[°C\], surface temperature above which the lining fades. Default 200 (L:
    /// organic linings).
    pub fade_temperature: f64,
    /// `k_fade` \[1/K\], fade: `μ −= s_μ·k_fade·(T_s − T_fade)` above `T_fade`, down to
    /// [`MIN_FADED_MU`]. Default 1e-3 (L: organic linings lose ≈ 0.1 of μ per 100 K).
    pub fade_rate: f64,
}

/// Smallest friction coefficient a faded lining keeps \[-\] (R: a glowing organic lining still
/// grips; keeps μ positive at any temperature).
pub const MIN_FADED_MU: f64 = 0.05;

impl Default for FrictionParams {
    fn default() -> Self {
        Self {
            radius: 0.18,
            coefficients: [0.28, 8e-3, -2.4e-4, 2.5e-6],
            stick_speed: 1.0,
            paper_torque_cap: false,
            scale: 1.0,
            max_sliding_speed: 40.0,
            slope: 0.0,
            fade_temperature: 200.0,
            fade_rate: 1e-3,
        }
    }
}

impl FrictionParams {
    /// `μ(ω_rel)`, the friction coefficient at slip speed `|ω_rel|` \[rad/s\].
    #[inline]
    pub fn mu(&self, omega_rel: f64) -> f64 {
        crate::friction::mu_curve(
            self.radius,
            self.max_sliding_speed,
            self.coefficients,
            self.scale,
            self.slope,
            omega_rel,
        )
    }

    /// Fade `s_μ·k_fade·max(0, T_s − T_fade)` \[-\]: what the surface temperature `T_s` \[°C\]
    /// takes off `μ` (before the [`MIN_FADED_MU`] floor).
    #[inline]
    pub fn fade(&self, surface_temperature: f64) -> f64 {
        self.scale * self.fade_rate * (surface_temperature - self.fade_temperature).max(0.0)
    }
}

/// Lining heat: friction surfaces and pressure plate + flywheel as two thermal nodes
/// (docs/MODEL.md §6.5; all R, for a 228 mm single-plate clutch).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ThermalParams {
    /// `C_s` \[J/K\], heat capacity of the friction surfaces (linings and the faces they heat
    /// within a second). Default 300 (R).
    pub surface_capacity: f64,
    /// `C_b` \[J/K\], heat capacity of pressure plate and flywheel. Default 4000 (R: ≈ 9 kg of
    /// cast iron).
    pub body_capacity: f64,
    /// `G` \[W/K\], conductance from the surfaces into the body. Default 40 (R).
    pub conductance: f64,
    /// `H` \[W/K\], convection from the body to the bell housing. Default 10 (R).
    pub convection: f64,
    /// `T_h` \[°C\], bell-housing air temperature. Default 60 (R).
    pub housing_temperature: f64,
    /// Temperature of both nodes at the start of an episode \[°C\] (unless the environment
    /// carries them over, `carry_temperatures`). Default 60 (R: in equilibrium with the housing).
    pub initial_temperature: f64,
}

impl Default for ThermalParams {
    fn default() -> Self {
        Self {
            surface_capacity: 300.0,
            body_capacity: 4000.0,
            conductance: 40.0,
            convection: 10.0,
            housing_temperature: 60.0,
            initial_temperature: 60.0,
        }
    }
}

/// Driveline and vehicle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DrivelineParams {
    /// `J_e` \[kg m²\], engine and flywheel. Default 0.2 (S).
    pub engine_inertia: f64,
    /// `J_c2` \[kg m²\], clutch disc. Default 0.01 (S).
    pub disc_inertia: f64,
    /// `J_g` \[kg m²\], gearbox, at its input shaft. Default 0.02 (R).
    pub gearbox_inertia: f64,
    /// `b_g` \[N m s/rad\], gearbox viscous loss at its input shaft. Default 0.01 (R).
    pub gearbox_damping: f64,
    /// `k_cg` \[N m/rad\], main shaft (torsional damper) stiffness. Default 2000 (S).
    pub main_shaft_stiffness: f64,
    /// `b_cg` \[N m s/rad\], main shaft damping. Default 35 (S).
    pub main_shaft_damping: f64,
    /// `k_gw` \[N m/rad\], drive shaft stiffness (at the wheel). Default 15e3 (R).
    pub drive_shaft_stiffness: f64,
    /// `b_gw` \[N m s/rad\], drive shaft damping. Default 50 (R).
    pub drive_shaft_damping: f64,
    /// Gear ratios \[-\], first gear first. Default 3.9 / 2.2 / 1.4 / 1.03 / 0.8 (R).
    pub gear_ratios: Vec<f64>,
    /// Final drive ratio \[-\]. Default 4.0 (R).
    pub final_drive: f64,
    /// Wheels, axles and brakes \[kg m²\], added to the vehicle's `m·r_w²`. Default 4 (R).
    pub wheel_inertia: f64,
    /// `r_w` \[m\], tyre rolling radius. Default 0.30 (R).
    pub tyre_radius: f64,
    /// `m` \[kg\], vehicle mass. Default 1300 (R).
    pub vehicle_mass: f64,
    /// `f_r` \[-\], rolling resistance coefficient. Default 0.012 (R).
    pub rolling_coefficient: f64,
    /// `C_d·A` \[m²\], aerodynamic drag area. Default 0.65 (R).
    pub drag_area: f64,
    /// Air density \[kg/m³\]. Default 1.2 (L).
    pub air_density: f64,
    /// Road grade \[rad\], positive uphill. Default 0.
    pub grade: f64,
}

impl Default for DrivelineParams {
    fn default() -> Self {
        Self {
            engine_inertia: 0.2,
            disc_inertia: 0.01,
            gearbox_inertia: 0.02,
            gearbox_damping: 0.01,
            main_shaft_stiffness: 2000.0,
            main_shaft_damping: 35.0,
            drive_shaft_stiffness: 15e3,
            drive_shaft_damping: 50.0,
            gear_ratios: vec![3.9, 2.2, 1.4, 1.03, 0.8],
            final_drive: 4.0,
            wheel_inertia: 4.0,
            tyre_radius: 0.30,
            vehicle_mass: 1300.0,
            rolling_coefficient: 0.012,
            drag_area: 0.65,
            air_density: 1.2,
            grade: 0.0,
        }
    }
}

impl DrivelineParams {
    /// `J_w` [kg m²]: vehicle mass at the tyre radius plus the wheels.
    pub fn wheel_side_inertia(&self) -> f64 {
        self.vehicle_mass * self.tyre_radius * self.tyre_radius + self.wheel_inertia
    }
}

/// Which engine model drives the flywheel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum EngineModel {
    /// `T_e = scenario.engine_torque`, held during the whole episode (the paper's bench; the
    /// default). The other engine parameters are not used.
    #[default]
    Held,
    /// The engine of docs/MODEL.md §6 ([`crate::engine`]): full-load curve, motoring drag, first-order
    /// torque response, rev limiter with fuel cut and idle governor, driven by the torque
    /// request of the TCU ([`TorqueManagementParams`]) or of the agent (`coordinated` action).
    Map,
}

/// The engine (docs/MODEL.md §6; all values R for a 1.6 l petrol engine unless marked L).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EngineParams {
    /// Engine model. Default `held` (today's scenario, bit for bit).
    pub model: EngineModel,
    /// `T_max(ω_e)` \[N m over rad/s\], full-load (net) torque curve, linear between points and
    /// constant beyond them. Default 120 N m at 85 rad/s, 180 N m over 250-450 rad/s,
    /// 140 N m at 650 rad/s (R).
    pub full_load: Table,
    /// `T_f = a + b·ω_e` motoring drag: `a` \[N m\]. Default 10 (R).
    pub drag_constant: f64,
    /// `T_f = a + b·ω_e` motoring drag: `b` \[N m s/rad\]. Default 0.02 (R).
    pub drag_slope: f64,
    /// Time constant of the torque response when the command rises \[s\] (manifold filling).
    /// Default 0.15 (L).
    pub rise_time_constant: f64,
    /// Time constant of the torque response when the command falls \[s\] (spark retard).
    /// Default 0.02 (L).
    pub fall_time_constant: f64,
    /// Rev limiter: fuel cut above this speed \[rad/s\]. Default 680 (L: 6500 rpm). Also the
    /// threshold of the `time_above_limiter` metric, for every engine model.
    pub limiter_cut_speed: f64,
    /// Rev limiter: fuel restored below this speed \[rad/s\]. Default 660 (L).
    pub limiter_restore_speed: f64,
    /// Idle governor set-point \[rad/s\]. Default 84 (L: 800 rpm).
    pub idle_speed: f64,
    /// Idle governor proportional gain \[N m s/rad\]. Default 1.2 (R: with the integral gain,
    /// ≈ 4 rad/s closed-loop bandwidth on `J_e` = 0.2 kg m² through the 0.15 s torque lag).
    pub idle_gain: f64,
    /// Idle governor integral gain \[N m/rad\]. Default 4 (R).
    pub idle_integral_gain: f64,
    /// Largest torque the idle governor adds \[N m\]. Default 60 (L).
    pub idle_torque_max: f64,
    /// Speed below which the engine stalls \[rad/s\]; the tasks with the map engine use it as
    /// the stall failure limit. Default 50 (L).
    pub stall_speed: f64,
}

impl Default for EngineParams {
    fn default() -> Self {
        Self {
            model: EngineModel::Held,
            full_load: Table::new(
                vec![85.0, 250.0, 450.0, 650.0],
                vec![120.0, 180.0, 180.0, 140.0],
            ),
            drag_constant: 10.0,
            drag_slope: 0.02,
            rise_time_constant: 0.15,
            fall_time_constant: 0.02,
            limiter_cut_speed: 680.0,
            limiter_restore_speed: 660.0,
            idle_speed: 84.0,
            idle_gain: 1.2,
            idle_integral_gain: 4.0,
            idle_torque_max: 60.0,
            stall_speed: 50.0,
        }
    }
}

/// The TCU's torque management around the engagement (docs/MODEL.md §6), evaluated once per control
/// period; used by the map engine only. The driver's demand is a pedal position `d` in
/// \[0, 1\] between closed throttle and full load: `T_d = d·T_max(ω_e) − (1 − d)·T_f(ω_e)`.
///
/// With `intervention`, the request is `cut_torque` while the clutch is open before lock-up
/// (`n_c = 0`), `sync_torque` while it slips under load, and after the TCU has seen lock-up
/// (`|ω_rel| < lock_slip` held `lock_hold`) it ramps linearly from the request at lock-up to
/// the driver's demand over `restore_time`. Without it, the request is the driver's demand.
/// Requests below `−T_f` ask for no fuel: the engine delivers its drag.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TorqueManagementParams {
    /// Torque intervention on (cut, synchronising request, restoration). Default true.
    pub intervention: bool,
    /// Request while the clutch is open before lock-up \[N m\]. Default −30 (R: a fuel cut,
    /// below the drag at every speed).
    pub cut_torque: f64,
    /// Request while the clutch slips under load before lock-up \[N m\]. Default −30 (R: an
    /// upshift pulls the engine down, so the request stays low).
    pub sync_torque: f64,
    /// Slip below which the TCU counts the clutch as locked \[rad/s\]. Default 1 (R).
    pub lock_slip: f64,
    /// How long the slip must stay below `lock_slip` \[s\]. Default 0.05 (R).
    pub lock_hold: f64,
    /// Duration of the restoration ramp to the driver's demand after lock-up \[s\].
    /// Default 0.25 (R: 0.2-0.3 s).
    pub restore_time: f64,
}

impl Default for TorqueManagementParams {
    fn default() -> Self {
        Self {
            intervention: true,
            cut_torque: -30.0,
            sync_torque: -30.0,
            lock_slip: 1.0,
            lock_hold: 0.05,
            restore_time: 0.25,
        }
    }
}

/// The named scenarios (docs/MODEL.md §3 and §6). `engagement` is the paper's (initial speeds given
/// directly); the others derive the initial speeds from the vehicle (see
/// [`ScenarioParams::vehicle_speed`]) and are meant for the map engine; their complete
/// presets are [`Params::for_task`] and [`crate::EnvConfig::for_task`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Task {
    /// The paper's last phase of a gearshift: `engine_speed` and `slip_speed` given. Default.
    #[default]
    Engagement,
    /// Upshift `gear − 1 → gear`: `ω_e = v·i_{gear−1}·i_f/r_w`, `ω_c2 = v·i_gear·i_f/r_w`.
    Upshift,
    /// Downshift `gear + 1 → gear`: `ω_e = v·i_{gear+1}·i_f/r_w`, `ω_c2 = v·i_gear·i_f/r_w`
    /// (the disc is faster); power-on with a driver demand, coasting without.
    Downshift,
    /// Launch from standstill: vehicle at rest in `gear` (1 or 2), engine at the idle
    /// governor's set-point, driver demand rising over `demand_rise_time`.
    Launch,
}

/// Where the actuator starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InitialActuator {
    /// Closed: no current, no pressure, bearing at rest on its 0 stop, plate clamped by the
    /// cushion spring (the start of the open-loop validation profile).
    Closed,
    /// Fully open: valve on its fill stop, chamber at supply pressure, bearing on its 9 mm stop.
    Open,
    /// Pre-filled: valve in its dead zone holding the bearing where the plate just touches
    /// the lining (`x_c2 = x_kiss`, `n_c = 0`), as AMTs do during synchronisation.
    KissPoint,
}

/// The engagement scenario: last phase of a gearshift.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScenarioParams {
    /// Engaged gear, 1-based index into `driveline.gear_ratios`. Default 2 (after a 1→2 upshift).
    pub gear: usize,
    /// `T_e` \[N m\], engine torque held during the engagement. Default 100 (R: 50-150).
    pub engine_torque: f64,
    /// `ω_e(0)` \[rad/s\], engine speed at the start. Default 450 (R: 4300 rpm).
    pub engine_speed: f64,
    /// `ω_rel(0) = ω_e − ω_c2` \[rad/s\]; positive after an upshift. Default 165 (R: 150-180).
    pub slip_speed: f64,
    /// Initial actuator state. Default `open`.
    pub initial_actuator: InitialActuator,
    /// The scenario. Default `engagement` (the paper's; the fields below are not used).
    pub task: Task,
    /// `v` \[m/s\], vehicle speed at the start of a shift (`upshift`, `downshift`).
    /// Default 15 (R: 54 km/h).
    pub vehicle_speed: f64,
    /// Driver demand `d` \[-\], pedal position in \[0, 1\] (see [`TorqueManagementParams`]);
    /// map engine only. Default 0.6 (R: 30-100 %).
    pub demand: f64,
    /// Time over which the demand rises linearly from 0 to `demand` \[s\]; 0 = held from the
    /// start. Default 0 (R; the launch uses 0.2).
    pub demand_rise_time: f64,
}

impl Default for ScenarioParams {
    fn default() -> Self {
        Self {
            gear: 2,
            engine_torque: 100.0,
            engine_speed: 450.0,
            slip_speed: 165.0,
            initial_actuator: InitialActuator::Open,
            task: Task::Engagement,
            vehicle_speed: 15.0,
            demand: 0.6,
            demand_rise_time: 0.0,
        }
    }
}

/// Integration settings (see `plant.rs` for the scheme).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NumericsParams {
    /// Largest sub-step \[s\]; a control period is split into `ceil(period/substep)` equal steps.
    /// Default 2.5e-5: the largest round divisor of 1 ms at which halving the step changes
    /// every Fig. 6 signal by < 0.1 % of its range (measured 0.067 %, see `plant.rs`).
    pub max_substep: f64,
    /// Settling tolerance of the actuation chain \[-\], relative to each chain variable's
    /// observation scale (`PlantState::VARIABLES`; e.g. 1 bar for pressures, 1 mm for
    /// positions). When the first sub-step of a period moves none of the chain's states
    /// (solenoid to plate) by more than this, the chain is settled: it is held for the rest of
    /// the period and only the driveline and engine are stepped (the chain does not depend on
    /// them). 0 steps the chain in every sub-step. Default 1e-9: the held chain then departs
    /// from the stepped one by at most `(n − 1)·1e-9` scales per period (measured effect in
    /// `tests/settled_chain.rs`).
    pub settle_tolerance: f64,
    /// Largest driveline sub-step `H` \[s\]: the driveline and the engine are stepped with
    /// `H = k·h`, `k` the largest divisor of the period's sub-step count with `k·h` at most
    /// this, under the mean clamp load of the `k` actuation-chain sub-steps it spans (the
    /// chain does not depend on them). A value at or below `max_substep` steps them with the
    /// chain (`k = 1`, the single-rate scheme). Default 5e-5 (`k = 2` at the default `h`):
    /// against `k = 1` no Fig. 6 or upshift signal moves by more than 0.035 % of its range;
    /// 1e-4 (`k = 4`) still converges but moves `T_c` at lock-up by 0.11 % (`plant.rs`).
    pub max_driveline_substep: f64,
}

impl Default for NumericsParams {
    fn default() -> Self {
        Self {
            max_substep: 2.5e-5,
            settle_tolerance: 1e-9,
            max_driveline_substep: 5e-5,
        }
    }
}

/// File formats for parameters and snapshots.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// TOML.
    Toml,
    /// JSON.
    Json,
}

impl Format {
    /// The format named by a file extension (`.toml` or `.json`).
    pub fn from_path(path: &Path) -> Result<Self> {
        match path.extension().and_then(|e| e.to_str()) {
            Some("toml") => Ok(Format::Toml),
            Some("json") => Ok(Format::Json),
            _ => Err(Error::input(
                "path",
                format!("{}: extension must be .toml or .json", path.display()),
            )),
        }
    }
}

impl Params {
    /// Parses parameters from text and validates them. A leading UTF-8 byte-order mark (as
    /// some editors write) is skipped.
    pub fn from_str_as(text: &str, format: Format) -> Result<Self> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let params: Params = match format {
            Format::Toml => toml::from_str(text).map_err(|e| Error::Parse {
                what: "TOML parameters".into(),
                message: e.to_string(),
            })?,
            Format::Json => serde_json::from_str(text).map_err(|e| Error::Parse {
                what: "JSON parameters".into(),
                message: e.to_string(),
            })?,
        };
        params.validate()?;
        Ok(params)
    }

    /// Reads and validates a `.toml` or `.json` parameter file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let format = Format::from_path(path)?;
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_str_as(&text, format).map_err(|e| match e {
            Error::Parse { message, .. } => Error::Parse {
                what: path.display().to_string(),
                message,
            },
            other => other,
        })
    }

    /// Serialises to text.
    pub fn to_string_as(&self, format: Format) -> String {
        match format {
            Format::Toml => toml::to_string(self).expect("parameters serialise to TOML"),
            Format::Json => serde_json::to_string_pretty(self).expect("parameters serialise"),
        }
    }

    /// The gear ratio times the final drive: `r_g` of docs/MODEL.md.
    pub fn overall_ratio(&self) -> f64 {
        self.driveline.gear_ratios[self.scenario.gear - 1] * self.driveline.final_drive
    }

    /// `(ω_e, ω_c2)` \[rad/s\] at the start of the episode, from the scenario's task (see
    /// [`Task`]).
    pub fn initial_speeds(&self) -> (f64, f64) {
        let sc = &self.scenario;
        let d = &self.driveline;
        let shaft = |gear: usize| {
            sc.vehicle_speed * d.gear_ratios[gear - 1] * d.final_drive / d.tyre_radius
        };
        match sc.task {
            Task::Engagement => (sc.engine_speed, sc.engine_speed - sc.slip_speed),
            Task::Upshift => (shaft(sc.gear - 1), shaft(sc.gear)),
            Task::Downshift => (shaft(sc.gear + 1), shaft(sc.gear)),
            Task::Launch => (self.engine.idle_speed, 0.0),
        }
    }

    /// The preset parameters of a task (docs/MODEL.md §6): the map engine with the TCU, and
    ///
    /// | task | gear | start | demand | actuator |
    /// |---|---|---|---|---|
    /// | `engagement` | the default parameters (held torque) | | | |
    /// | `upshift` | 2 → 3 | 15 m/s (ω_e 440, ω_c2 280 rad/s) | 60 %, torque cut and synchronising request −30 N m, restored over 0.25 s | open |
    /// | `downshift` | 4 → 3 | 15 m/s (ω_e 206, ω_c2 280 rad/s) | 60 % (power-on), no intervention | open |
    /// | `launch` | 1 | at rest, engine at idle (84 rad/s) | 0 → 70 % in 0.2 s, no intervention | open |
    pub fn for_task(task: Task) -> Self {
        let mut p = Params::default();
        if task == Task::Engagement {
            return p;
        }
        p.engine.model = EngineModel::Map;
        p.scenario.task = task;
        match task {
            Task::Engagement => {}
            Task::Upshift => {
                p.scenario.gear = 3;
                p.scenario.vehicle_speed = 15.0;
                p.scenario.demand = 0.6;
            }
            Task::Downshift => {
                p.scenario.gear = 3;
                p.scenario.vehicle_speed = 15.0;
                p.scenario.demand = 0.6;
                p.tcu.intervention = false;
            }
            Task::Launch => {
                p.scenario.gear = 1;
                p.scenario.vehicle_speed = 0.0;
                p.scenario.demand = 0.7;
                p.scenario.demand_rise_time = 0.2;
                p.tcu.intervention = false;
            }
        }
        p
    }

    /// Checks every field; reports all bad ones at once: signs, definitions and relations
    /// here, the physically plausible range of every number in [`crate::plausible`].
    pub fn validate(&self) -> Result<()> {
        let mut v = Validator::new();
        v.scope("solenoid", |v| {
            let s = &self.solenoid;
            v.positive("force_constant", s.force_constant);
            v.positive("time_constant", s.time_constant);
            v.positive("resistance", s.resistance);
            v.finite("current_min", s.current_min);
            if v.finite("current_max", s.current_max) && s.current_max <= s.current_min {
                v.fail("current_max", s.current_max, "must exceed current_min");
            }
        });
        v.scope("valve", |v| {
            let s = &self.valve;
            v.positive("spool_mass", s.spool_mass);
            v.positive("spring_rate", s.spring_rate);
            v.finite("preload", s.preload);
            v.non_negative("damping", s.damping);
            v.positive("stroke", s.stroke);
            v.finite("fill_overlap", s.fill_overlap);
            v.finite("dump_overlap", s.dump_overlap);
            if s.dump_overlap > s.fill_overlap {
                v.fail(
                    "dump_overlap",
                    s.dump_overlap,
                    format!(
                        "dead zone inverted: must not exceed fill_overlap = {}",
                        s.fill_overlap
                    ),
                );
            }
            if s.fill_overlap >= s.stroke || s.dump_overlap <= -s.stroke {
                v.fail(
                    "fill_overlap",
                    format!("[{}, {}]", s.dump_overlap, s.fill_overlap),
                    format!("dead zone must lie inside the stroke ±{}", s.stroke),
                );
            }
            v.positive("area_gradient", s.area_gradient);
            v.positive("port_area_max", s.port_area_max);
            v.finite("discharge_coefficient", s.discharge_coefficient);
            v.finite("flow_force_coefficient", s.flow_force_coefficient);
            v.finite("tank_pressure", s.tank_pressure);
            if v.finite("supply_pressure", s.supply_pressure)
                && s.supply_pressure <= s.tank_pressure
            {
                v.fail(
                    "supply_pressure",
                    s.supply_pressure,
                    "must exceed tank_pressure",
                );
            }
            v.positive("laminar_pressure", s.laminar_pressure);
        });
        v.scope("fluid", |v| {
            let s = &self.fluid;
            v.finite("temperature", s.temperature);
            v.positive("density", s.density);
            v.positive("kinematic_viscosity", s.kinematic_viscosity);
            // Its lower bound (the Walther law's) is in the plausible table.
            if v.finite("kinematic_viscosity_100", s.kinematic_viscosity_100)
                && s.kinematic_viscosity_100 >= s.kinematic_viscosity
            {
                v.fail(
                    "kinematic_viscosity_100",
                    s.kinematic_viscosity_100,
                    format!(
                        "must be below kinematic_viscosity = {} m²/s (oil thins when hot)",
                        s.kinematic_viscosity
                    ),
                );
            }
            v.positive("line_bulk_modulus", s.line_bulk_modulus);
            v.positive("chamber_bulk_modulus", s.chamber_bulk_modulus);
            v.finite(
                "bulk_modulus_temperature_coefficient",
                s.bulk_modulus_temperature_coefficient,
            );
        });
        v.scope("line", |v| {
            let s = &self.line;
            v.positive("length", s.length);
            v.positive("inner_radius", s.inner_radius);
        });
        v.scope("actuator", |v| {
            let s = &self.actuator;
            v.positive("piston_area", s.piston_area);
            v.positive("dead_volume", s.dead_volume);
            v.positive("bearing_mass", s.bearing_mass);
            v.non_negative("bearing_damping", s.bearing_damping);
            v.positive("bearing_travel", s.bearing_travel);
            v.positive("lever_ratio", s.lever_ratio);
            s.belleville_engage.validate(v, "belleville_engage");
            s.belleville_disengage.validate(v, "belleville_disengage");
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
        });
        v.scope("plate", |v| {
            let s = &self.plate;
            v.positive("mass", s.mass);
            v.non_negative("damping", s.damping);
            v.positive("lining_stiffness", s.lining_stiffness);
            v.positive("kiss_travel", s.kiss_travel);
            v.finite("contact_damping", s.contact_damping);
            v.finite("kiss_point_offset", s.kiss_point_offset);
            if v.finite("lift_stop", s.lift_stop) && s.lift_stop <= s.contact_position() {
                v.fail(
                    "lift_stop",
                    s.lift_stop,
                    "must exceed kiss_travel (the plate must lift clear)",
                );
            }
            s.cushion.validate(v, "cushion");
        });
        v.scope("friction", |v| {
            let s = &self.friction;
            v.positive("radius", s.radius);
            v.positive("stick_speed", s.stick_speed);
            v.positive("scale", s.scale);
            v.positive("max_sliding_speed", s.max_sliding_speed);
            v.finite("slope", s.slope);
            v.finite("fade_temperature", s.fade_temperature);
            v.finite("fade_rate", s.fade_rate);
            for (i, c) in s.coefficients.iter().enumerate() {
                v.finite(&format!("coefficients[{i}]"), *c);
            }
            // μ must stay positive over any slip an engagement can reach (0..1000 rad/s).
            if s.coefficients.iter().all(|c| c.is_finite()) && s.scale.is_finite() {
                if let Some(w) = (0..=1000).map(f64::from).find(|&w| s.mu(w) <= 0.0) {
                    v.fail(
                        "coefficients",
                        format!("{:?}", s.coefficients),
                        format!("μ ≤ 0 at ω_rel = {w} rad/s"),
                    );
                }
            }
        });
        v.scope("thermal", |v| {
            let t = &self.thermal;
            for (name, value) in [
                ("surface_capacity", t.surface_capacity),
                ("body_capacity", t.body_capacity),
                ("conductance", t.conductance),
                ("convection", t.convection),
                ("housing_temperature", t.housing_temperature),
                ("initial_temperature", t.initial_temperature),
            ] {
                v.finite(name, value);
            }
        });
        v.scope("driveline", |v| {
            let s = &self.driveline;
            v.positive("engine_inertia", s.engine_inertia);
            v.positive("disc_inertia", s.disc_inertia);
            v.positive("gearbox_inertia", s.gearbox_inertia);
            v.non_negative("gearbox_damping", s.gearbox_damping);
            v.positive("main_shaft_stiffness", s.main_shaft_stiffness);
            v.non_negative("main_shaft_damping", s.main_shaft_damping);
            v.positive("drive_shaft_stiffness", s.drive_shaft_stiffness);
            v.non_negative("drive_shaft_damping", s.drive_shaft_damping);
            if s.gear_ratios.is_empty() {
                v.fail("gear_ratios", "[]", "needs at least one gear");
            }
            for (i, r) in s.gear_ratios.iter().enumerate() {
                v.positive(&format!("gear_ratios[{i}]"), *r);
            }
            v.positive("final_drive", s.final_drive);
            v.non_negative("wheel_inertia", s.wheel_inertia);
            v.positive("tyre_radius", s.tyre_radius);
            v.positive("vehicle_mass", s.vehicle_mass);
            v.non_negative("rolling_coefficient", s.rolling_coefficient);
            v.non_negative("drag_area", s.drag_area);
            v.non_negative("air_density", s.air_density);
            v.finite("grade", s.grade);
        });
        v.scope("scenario", |v| {
            let s = &self.scenario;
            if s.gear == 0 || s.gear > self.driveline.gear_ratios.len() {
                v.fail(
                    "gear",
                    s.gear,
                    format!("must lie in 1..={}", self.driveline.gear_ratios.len()),
                );
            }
            v.finite("engine_torque", s.engine_torque);
            v.positive("engine_speed", s.engine_speed);
            v.finite("demand", s.demand);
            v.finite("demand_rise_time", s.demand_rise_time);
            v.finite("vehicle_speed", s.vehicle_speed);
            let gears = self.driveline.gear_ratios.len();
            match s.task {
                Task::Upshift if s.gear < 2 => {
                    v.fail("gear", s.gear, "an upshift ends in gear 2 or higher");
                }
                Task::Downshift if s.gear >= gears => {
                    v.fail(
                        "gear",
                        s.gear,
                        format!("a downshift ends below the top gear {gears}"),
                    );
                }
                Task::Upshift | Task::Downshift if s.vehicle_speed <= 0.0 => {
                    v.fail(
                        "vehicle_speed",
                        s.vehicle_speed,
                        "a shift needs a moving vehicle (> 0)",
                    );
                }
                _ => {}
            }
            if s.task == Task::Engagement
                && v.finite("slip_speed", s.slip_speed)
                && s.engine_speed - s.slip_speed <= 0.0
            {
                v.fail(
                    "slip_speed",
                    s.slip_speed,
                    "disc speed engine_speed - slip_speed must be > 0",
                );
            }
        });
        v.scope("engine", |v| {
            let e = &self.engine;
            e.full_load.validate(v, "full_load");
            v.non_negative("drag_constant", e.drag_constant);
            v.non_negative("drag_slope", e.drag_slope);
            v.positive("rise_time_constant", e.rise_time_constant);
            v.positive("fall_time_constant", e.fall_time_constant);
            v.positive("limiter_restore_speed", e.limiter_restore_speed);
            if v.finite("limiter_cut_speed", e.limiter_cut_speed)
                && e.limiter_cut_speed <= e.limiter_restore_speed
            {
                v.fail(
                    "limiter_cut_speed",
                    e.limiter_cut_speed,
                    "must exceed limiter_restore_speed (hysteresis)",
                );
            }
            v.positive("idle_speed", e.idle_speed);
            v.non_negative("idle_gain", e.idle_gain);
            v.non_negative("idle_integral_gain", e.idle_integral_gain);
            v.non_negative("idle_torque_max", e.idle_torque_max);
            v.non_negative("stall_speed", e.stall_speed);
            if e.stall_speed >= e.idle_speed {
                v.fail("stall_speed", e.stall_speed, "must be below idle_speed");
            }
        });
        v.scope("tcu", |v| {
            let t = &self.tcu;
            v.finite("cut_torque", t.cut_torque);
            v.finite("sync_torque", t.sync_torque);
            v.positive("lock_slip", t.lock_slip);
            v.non_negative("lock_hold", t.lock_hold);
            v.non_negative("restore_time", t.restore_time);
        });
        v.scope("numerics", |v| {
            v.finite("max_substep", self.numerics.max_substep);
            v.non_negative("settle_tolerance", self.numerics.settle_tolerance);
            v.finite("max_driveline_substep", self.numerics.max_driveline_substep);
        });
        // Every number within its physically plausible range (one table), except the fields
        // already reported above.
        crate::plausible::check(self, &mut v);
        v.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_roundtrips() {
        let p = Params::default();
        p.validate().unwrap();
        for f in [Format::Toml, Format::Json] {
            let q = Params::from_str_as(&p.to_string_as(f), f).unwrap();
            assert_eq!(p, q);
        }
    }

    #[test]
    fn partial_file_keeps_defaults() {
        let p = Params::from_str_as("[valve]\nspool_mass = 0.01\n", Format::Toml).unwrap();
        assert_eq!(p.valve.spool_mass, 0.01);
        assert_eq!(p.valve.spring_rate, ValveParams::default().spring_rate);
    }

    #[test]
    fn reports_every_bad_field() {
        let mut p = Params::default();
        p.valve.spool_mass = -1.0;
        p.valve.dump_overlap = 0.2e-3;
        p.fluid.density = f64::NAN;
        p.actuator.belleville_engage.x.swap(3, 4);
        p.scenario.gear = 9;
        let msg = p.validate().unwrap_err().to_string();
        for needle in [
            "valve.spool_mass = -1: must be > 0",
            "valve.dump_overlap",
            "dead zone inverted",
            "fluid.density = NaN: must be finite",
            "actuator.belleville_engage.x[",
            "strictly increasing",
            "scenario.gear = 9",
        ] {
            assert!(msg.contains(needle), "missing {needle:?} in {msg}");
        }
    }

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

    #[test]
    fn oil_temperature_is_validated() {
        let mut p = Params::default();
        p.fluid.temperature = -60.0;
        p.fluid.kinematic_viscosity_100 = 2e-5;
        let msg = p.validate().unwrap_err().to_string();
        assert!(msg.contains("fluid.temperature = -60"), "{msg}");
        assert!(msg.contains("fluid.kinematic_viscosity_100"), "{msg}");
    }

    #[test]
    fn a_byte_order_mark_is_skipped_in_both_formats() {
        let dir = std::env::temp_dir().join(format!("env-core-bom-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (name, text) in [
            ("p.toml", "\u{feff}[valve]\nspool_mass = 0.01\n"),
            ("p.json", "\u{feff}{\"valve\": {\"spool_mass\": 0.01}}"),
        ] {
            let path = dir.join(name);
            std::fs::write(&path, text).unwrap();
            let p = Params::from_file(&path).unwrap();
            assert_eq!(p.valve.spool_mass, 0.01, "{name}");
            let format = Format::from_path(&path).unwrap();
            assert_eq!(Params::from_str_as(text, format).unwrap(), p);
        }
        std::fs::remove_dir_all(&dir).unwrap();
        // Only one mark, only at the start.
        assert!(Params::from_str_as("\u{feff}\u{feff}{}", Format::Json).is_err());
    }

    #[test]
    fn unknown_field_is_a_parse_error() {
        let e = Params::from_str_as("[valve]\nspool_mas = 0.01\n", Format::Toml).unwrap_err();
        assert!(e.to_string().contains("spool_mas"), "{e}");
    }
}
