//! One plant: the whole signal chain of docs/MODEL.md §1 stepped over a control period.
//!
//! # Integration scheme
//! A control period (default 1 ms) is split into `n = ceil(period/max_substep)` equal
//! sub-steps `h` (default 25 µs). Each sub-step is a symmetric (Strang) composition: the
//! chain in signal order over `h/2`, then in reverse order over `h/2` with each part's
//! adjoint step, so that every first-order error of the first half is cancelled by the
//! second and the sub-step is second order. Each part gets the treatment its stiffness
//! calls for:
//!
//! 1. solenoid: exact (linear, current held);
//! 2. spool, bearing, plate, driveline shafts: Störmer-Verlet (kick-drift, then drift-kick),
//!    damping implicit in the first kick and explicit in the last (together trapezoidal),
//!    inelastic stops that also hold the velocity in the second kick;
//! 3. line: exact step of its modes with the outlet pressure held and the inlet flow
//!    varying linearly over the half step (first-order hold, [`crate::line`]); the inlet
//!    flow's end value is solved *implicitly* against the end pressure, because the
//!    orifice-line loop is stiff when the pressure drop is small (time constant ≈ 1 µs); in
//!    the second half the spool drifts before the line so that the orifice sees the
//!    end-of-step opening;
//! 4. chamber: explicit, charged with exactly the volume the piston swept over the
//!    sub-step (bearing velocity times `h/2` in the first half, the rest of the actual
//!    displacement in the second): the bearing's stop then cannot spill or create fluid;
//! 5. Belleville hysteresis band: Moreau time-stepping in both bearing kicks; the force
//!    passed to the plate is the band edge at the bearing's new position;
//! 6. clutch torque: solved implicitly in the slip in both driveline kicks (the stick band
//!    is stiff); the reported `T_c` is the friction law at the end-of-step slip and load.
//!
//! The parts that are stiff for an explicit method (orifice-line loop, stick band) are
//! implicit and L-stable, so nothing rings; the others are resolved (fastest: the
//! chamber-bearing oscillator at ≈ 10⁴ rad/s, `h/2·ω` ≈ 0.12). Measured on the Fig. 6
//! profile (`tests/convergence.rs`), halving the default `h` changes every signal by at most
//! 0.067 % of its range (the bearing velocity at its stop) and `h/16` by at most 0.089 %;
//! with the former first-order scheme at `h` = 10 µs (same cost as 20 µs here) the impacts
//! cost 0.2-1.6 % per halving. What made the difference: the adjoint second half, the
//! displacement-consistent chamber (the water hammer when the bearing hits its stop), and
//! handing the plate the Belleville force of the bearing's new position.
//!
//! Settled chain: the actuation chain (solenoid to plate) does not depend on the driveline, so
//! when a period's first sub-step moves none of its values by more than
//! `numerics.settle_tolerance` times the value's observation scale, the chain is held for the
//! rest of the period and only the driveline and engine are stepped ([`ChainStep::Held`]);
//! decided from the period's start state alone, so independent of thread count and layout.
//!
//! Values below 1e-150 are flushed to zero after each period ([`PlantModel::step`]):
//! decaying hydraulic states would otherwise sink into subnormal numbers, ≈ 20× slower.

use crate::actuator::{Actuator, BearingState};
use crate::driveline::{Driveline, DrivelineState, EnergyLedger};
use crate::engine::{Engine, EngineState};
use crate::error::{Error, Result};
use crate::friction::Friction;
use crate::line::{LineModel, LineState, LineStep};
use crate::params::{EngineModel, InitialActuator, Params, Task, MAX_LINE_MODES};
use crate::plate::{Plate, PlateState};
use crate::solenoid::Solenoid;
use crate::tcu::{Tcu, TcuInput, TcuState};
use crate::thermal::{Thermal, ThermalState};
use crate::valve::{SpoolState, Valve};
use serde::{Deserialize, Serialize};

macro_rules! plant_state {
    ($( #[doc = $doc:literal] $field:ident => $sym:literal, $unit:literal, $obs:expr, $part:ident, )*) => {
        /// Complete state of one plant, plus the algebraic outputs of its last sub-step.
        ///
        /// Scalars are listed in [`PlantState::NAMES`] (docs/MODEL.md symbols) and described, with
        /// units and observation scales, in [`PlantState::VARIABLES`]; the line's modal states
        /// follow as `line_p{i}` and `line_q{i}`.
        #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
        #[serde(default)]
        pub struct PlantState {
            $( #[doc = $doc] pub $field: f64, )*
            /// Modal states of the fluid line.
            pub line: LineState,
        }

        impl PlantState {
            /// Names of the scalar fields, in storage order.
            pub const NAMES: &'static [&'static str] = &[$($sym),*];
            /// The scalar fields in storage order: name, SI unit, observation unit and scale.
            /// The one table from which the full observation set and `clutch-sim`'s CSV
            /// columns derive.
            pub const VARIABLES: &'static [StateVariable] = &[
                $( StateVariable { name: $sym, unit: $unit, observed: $obs, part: Part::$part }, )*
            ];
            /// Number of stored values: scalars then `2 × MAX_LINE_MODES` line states.
            pub const LEN: usize = Self::NAMES.len() + 2 * MAX_LINE_MODES;

            /// Builds a state from its values in storage order.
            #[inline]
            pub fn read(mut value: impl FnMut(usize) -> f64) -> Self {
                let mut k = 0;
                let mut next = || { k += 1; value(k - 1) };
                let mut s = Self { $( $field: next(), )* line: LineState::default() };
                for i in 0..MAX_LINE_MODES { s.line.p[i] = next(); }
                for i in 0..MAX_LINE_MODES { s.line.q[i] = next(); }
                s
            }

            /// Visits every value in storage order.
            #[inline]
            pub fn write(&self, mut put: impl FnMut(usize, f64)) {
                let mut k = 0;
                $( put(k, self.$field); k += 1; )*
                for i in 0..MAX_LINE_MODES { put(k + i, self.line.p[i]); }
                for i in 0..MAX_LINE_MODES { put(k + MAX_LINE_MODES + i, self.line.q[i]); }
            }
        }
    };
}

/// One scalar of [`PlantState`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateVariable {
    /// Name (docs/MODEL.md symbol).
    pub name: &'static str,
    /// SI unit.
    pub unit: &'static str,
    /// Unit and scale (SI value per unit) of its entry in the full observation and in the
    /// trajectory CSV; `None` for the bookkeeping outputs (energy ledger, wheel acceleration).
    pub observed: Option<(&'static str, f64)>,
    /// The part of the model it belongs to: the optional parts' variables are observed (and
    /// written to the CSV) only when the part is enabled.
    pub part: Part,
}

/// Parts of the model whose state variables are observed only when enabled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    /// Always present.
    Core,
    /// The map engine and the TCU (`engine.model = "map"`).
    Engine,
}

impl Part {
    /// Whether the part is enabled in `params`.
    pub fn enabled(self, params: &Params) -> bool {
        match self {
            Part::Core => true,
            Part::Engine => params.engine.model == EngineModel::Map,
        }
    }
}

/// Units and scales of the line's modal states `line_p{i}`, `line_q{i}` (SI unit,
/// observation unit, scale).
pub const LINE_MODE_UNITS: [(&str, &str, &str, f64); 2] = [
    ("line_p", "Pa", "bar", 1e5),
    ("line_q", "m³/s", "1e-4 m³/s", 1e-4),
];

plant_state! {
    /// `t` \[s\], simulated time.
    t => "t", "s", Some(("s", 1.0)), Core,
    /// `i_c` \[A\], coil current applied over the last period (clipped to the range).
    i_c => "i_c", "A", Some(("A", 1.0)), Core,
    /// `f_m` \[N\], magnet force.
    f_m => "f_m", "N", Some(("10 N", 10.0)), Core,
    /// `x_v` \[m\], spool position (positive towards fill).
    x_v => "x_v", "m", Some(("mm", 1e-3)), Core,
    /// `v_v` \[m/s\], spool velocity.
    v_v => "v_v", "m/s", Some(("m/s", 1.0)), Core,
    /// `q_1` \[m³/s\], valve flow into the line.
    q_1 => "q_1", "m³/s", Some(("1e-4 m³/s", 1e-4)), Core,
    /// `p_1` \[Pa\], line inlet pressure.
    p_1 => "p_1", "Pa", Some(("bar", 1e5)), Core,
    /// `q_2` \[m³/s\], line flow into the chamber.
    q_2 => "q_2", "m³/s", Some(("1e-4 m³/s", 1e-4)), Core,
    /// `p_2` \[Pa\], chamber pressure.
    p_2 => "p_2", "Pa", Some(("bar", 1e5)), Core,
    /// `x_c1` \[m\], bearing position (positive opening).
    x_c1 => "x_c1", "m", Some(("mm", 1e-3)), Core,
    /// `v_c1` \[m/s\], bearing velocity.
    v_c1 => "v_c1", "m/s", Some(("m/s", 1.0)), Core,
    /// `f_b` \[N\], Belleville force at the bearing.
    f_b => "f_b", "N", Some(("kN", 1e3)), Core,
    /// `x_c2` \[m\], pressure-plate lift (0 = fully clamped).
    x_c2 => "x_c2", "m", Some(("mm", 1e-3)), Core,
    /// `v_c2` \[m/s\], plate velocity.
    v_c2 => "v_c2", "m/s", Some(("m/s", 1.0)), Core,
    /// `n_c` \[N\], clamp load.
    n_c => "n_c", "N", Some(("kN", 1e3)), Core,
    /// `μ` \[-\], friction coefficient.
    mu => "mu", "-", Some(("-", 1.0)), Core,
    /// `T_c` \[N m\], clutch torque.
    t_c => "T_c", "N m", Some(("100 N m", 100.0)), Core,
    /// `ω_e` \[rad/s\], engine speed.
    omega_e => "omega_e", "rad/s", Some(("100 rad/s", 100.0)), Core,
    /// `ω_c2` \[rad/s\], disc speed.
    omega_c2 => "omega_c2", "rad/s", Some(("100 rad/s", 100.0)), Core,
    /// `ω_g` \[rad/s\], gearbox input speed.
    omega_g => "omega_g", "rad/s", Some(("100 rad/s", 100.0)), Core,
    /// `ω_w` \[rad/s\], wheel speed.
    omega_w => "omega_w", "rad/s", Some(("100 rad/s", 100.0)), Core,
    /// `θ_cg` \[rad\], main-shaft twist.
    theta_cg => "theta_cg", "rad", Some(("0.1 rad", 0.1)), Core,
    /// `θ_gw` \[rad\], drive-shaft twist.
    theta_gw => "theta_gw", "rad", Some(("0.1 rad", 0.1)), Core,
    /// `ω̇_w` \[rad/s²\], wheel acceleration over the last sub-step.
    wheel_accel => "wheel_accel", "rad/s²", None, Core,
    /// `∫T_e·ω_e dt` \[J\].
    engine_work => "engine_work", "J", None, Core,
    /// `∫T_c·ω_rel dt` \[J\].
    friction_loss => "friction_loss", "J", None, Core,
    /// Viscous losses of shafts and gearbox \[J\].
    damping_loss => "damping_loss", "J", None, Core,
    /// Work against the road load \[J\].
    road_work => "road_work", "J", None, Core,
    /// `T_e` \[N m\], delivered engine torque (held: `scenario.engine_torque`).
    t_e => "T_e", "N m", Some(("100 N m", 100.0)), Engine,
    /// `T_req` \[N m\], engine torque request of the last period (TCU or agent).
    t_req => "T_req", "N m", Some(("100 N m", 100.0)), Engine,
    /// `T_air` \[N m\], air-path torque of the engine (the lagged command).
    t_air => "T_air", "N m", Some(("100 N m", 100.0)), Engine,
    /// Fuel cut by the rev limiter (1) or not (0).
    fuel_cut => "fuel_cut", "-", Some(("-", 1.0)), Engine,
    /// Integral part of the idle governor \[N m\].
    governor => "governor", "N m", Some(("100 N m", 100.0)), Engine,
    /// How long the TCU has seen the slip below its lock threshold \[s\].
    tcu_lock_time => "tcu_lock_time", "s", Some(("s", 1.0)), Engine,
    /// Time since the TCU confirmed lock-up \[s\] (−1 before).
    tcu_since_lock => "tcu_since_lock", "s", Some(("s", 1.0)), Engine,
    /// Start of the TCU's restoration ramp \[N m\].
    tcu_ramp_from => "tcu_ramp_from", "N m", Some(("100 N m", 100.0)), Engine,
    /// `T_s` \[°C\], temperature of the friction surfaces.
    temp_surface => "temp_surface", "°C", Some(("100 °C", 100.0)), Core,
    /// `T_b` \[°C\], temperature of pressure plate and flywheel.
    temp_body => "temp_body", "°C", Some(("100 °C", 100.0)), Core,
    /// Heat convected from the body node to the housing \[J\].
    heat_convected => "heat_convected", "J", None, Core,
}

impl PlantState {
    /// Index of a scalar by its name in [`PlantState::NAMES`].
    pub fn index_of(name: &str) -> Option<usize> {
        Self::NAMES.iter().position(|n| *n == name)
    }

    /// The driveline part.
    pub fn driveline(&self) -> DrivelineState {
        DrivelineState {
            omega_e: self.omega_e,
            omega_c2: self.omega_c2,
            omega_g: self.omega_g,
            omega_w: self.omega_w,
            theta_cg: self.theta_cg,
            theta_gw: self.theta_gw,
        }
    }

    /// The energy ledger part.
    pub fn ledger(&self) -> EnergyLedger {
        EnergyLedger {
            engine_work: self.engine_work,
            friction_loss: self.friction_loss,
            damping_loss: self.damping_loss,
            road_work: self.road_work,
        }
    }

    /// Whether every value is finite.
    pub fn is_finite(&self) -> bool {
        let mut ok = true;
        self.write(|_, v| ok &= v.is_finite());
        ok
    }
}

/// One plant: its parameters and everything derived from them for a given control period.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantModel {
    params: Params,
    solenoid: Solenoid,
    valve: Valve,
    line_model: LineModel,
    line: LineStep,
    actuator: Actuator,
    plate: Plate,
    friction: Friction,
    driveline: Driveline,
    engine: Engine,
    tcu: Tcu,
    thermal: Thermal,
    control_period: f64,
    substep: f64,
    substeps: usize,
    settle: Option<SettleTolerance>,
}

/// Whether a period stepped the actuation chain in every sub-step or held it after the first
/// (see [`NumericsParams::settle_tolerance`](crate::params::NumericsParams::settle_tolerance)).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChainStep {
    /// Stepped in every sub-step.
    Stepped,
    /// Settled: stepped in the first sub-step only, then held.
    Held,
}

/// Largest change over one sub-step of each actuation-chain value at which the chain counts as
/// settled: `numerics.settle_tolerance` times the value's observation scale.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SettleTolerance {
    f_m: f64,
    spool_x: f64,
    spool_v: f64,
    flow: f64,
    pressure: f64,
    bearing_x: f64,
    bearing_v: f64,
    f_b: f64,
    plate_x: f64,
    plate_v: f64,
    line_p: f64,
    line_q: f64,
}

impl SettleTolerance {
    /// `None` for a zero tolerance (the chain is stepped in every sub-step).
    fn new(relative: f64) -> Option<Self> {
        if relative <= 0.0 {
            return None;
        }
        let scale = |name: &str| {
            PlantState::VARIABLES
                .iter()
                .find(|v| v.name == name)
                .and_then(|v| v.observed)
                .map_or(1.0, |(_, scale)| scale)
        };
        let mode_scale = |i: usize| LINE_MODE_UNITS[i].3;
        // `q_1`/`q_2` and `p_1`/`p_2` share their scales.
        Some(Self {
            f_m: relative * scale("f_m"),
            spool_x: relative * scale("x_v"),
            spool_v: relative * scale("v_v"),
            flow: relative * scale("q_1"),
            pressure: relative * scale("p_1"),
            bearing_x: relative * scale("x_c1"),
            bearing_v: relative * scale("v_c1"),
            f_b: relative * scale("f_b"),
            plate_x: relative * scale("x_c2"),
            plate_v: relative * scale("v_c2"),
            line_p: relative * mode_scale(0),
            line_q: relative * mode_scale(1),
        })
    }
}

impl PlantModel {
    /// Validates `params` and discretises for `control_period` \[s\].
    pub fn new(params: Params, control_period: f64) -> Result<Self> {
        if !(control_period.is_finite() && control_period > 0.0 && control_period <= 1.0) {
            return Err(Error::input(
                "control_period",
                format!("{control_period}: must be finite and in (0, 1] s"),
            ));
        }
        params.validate()?;
        Ok(Self::from_validated(params, control_period))
    }

    /// [`PlantModel::new`] for parameters and a control period in `(0, 1]` s that have been
    /// validated already (a validated environment's episode draws): no second validation.
    pub fn from_validated(params: Params, control_period: f64) -> Self {
        let substeps = (control_period / params.numerics.max_substep)
            .ceil()
            .max(1.0) as usize;
        let h = control_period / substeps as f64;
        let line_model = LineModel::new(&params.fluid, &params.line);
        Self {
            solenoid: Solenoid::new(&params.solenoid, 0.5 * h),
            valve: Valve::new(&params.valve, &params.fluid),
            line: line_model.discretise(0.5 * h),
            line_model,
            actuator: Actuator::new(&params.actuator, &params.fluid),
            plate: Plate::new(&params.plate, params.actuator.lever_ratio),
            friction: Friction::new(&params.friction),
            driveline: Driveline::new(&params),
            engine: Engine::new(&params, 0.5 * h),
            tcu: Tcu::new(&params),
            thermal: Thermal::new(&params.thermal, control_period),
            control_period,
            substep: h,
            substeps,
            settle: SettleTolerance::new(params.numerics.settle_tolerance),
            params,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }
    /// Control period \[s\].
    pub fn control_period(&self) -> f64 {
        self.control_period
    }
    /// Sub-step `h` \[s\].
    pub fn substep(&self) -> f64 {
        self.substep
    }
    /// The valve.
    pub fn valve(&self) -> &Valve {
        &self.valve
    }
    /// The line's continuous model.
    pub fn line_model(&self) -> &LineModel {
        &self.line_model
    }
    /// The actuator.
    pub fn actuator(&self) -> &Actuator {
        &self.actuator
    }
    /// The plate.
    pub fn plate(&self) -> &Plate {
        &self.plate
    }
    /// The friction law.
    pub fn friction(&self) -> &Friction {
        &self.friction
    }
    /// The driveline.
    pub fn driveline(&self) -> &Driveline {
        &self.driveline
    }
    /// The engine.
    pub fn engine(&self) -> &Engine {
        &self.engine
    }
    /// The TCU's torque management.
    pub fn tcu(&self) -> &Tcu {
        &self.tcu
    }
    /// The lining's thermal model.
    pub fn thermal(&self) -> &Thermal {
        &self.thermal
    }

    /// Clips a current command to the coil's range \[A\].
    pub fn clip_current(&self, i_c: f64) -> f64 {
        let s = &self.params.solenoid;
        i_c.clamp(s.current_min, s.current_max)
    }

    /// The scenario's initial state, at rest in its actuator position (see
    /// [`InitialActuator`]) with the driveline coasting.
    pub fn initial_state(&self) -> PlantState {
        let p = &self.params;
        let sc = &p.scenario;
        let (i_c, x_c1, p_2, f_b) = match sc.initial_actuator {
            InitialActuator::Closed => (
                p.solenoid.current_min,
                0.0,
                p.valve.tank_pressure,
                self.actuator.belleville(0.0).1,
            ),
            InitialActuator::Open => {
                let x = p.actuator.bearing_travel;
                (
                    p.solenoid.current_max,
                    x,
                    p.valve.supply_pressure,
                    self.actuator.belleville(x).0,
                )
            }
            InitialActuator::KissPoint => {
                // Approached from open (moving −x), the bearing rests on the disengage curve
                // where the plate just touches: c_r·f_bc(x) = f_cu(x_kiss), first crossing.
                let f_b = self.plate.cushion(p.plate.contact_position()) / p.actuator.lever_ratio;
                let x = first_crossing(
                    |x| self.actuator.belleville(x).1,
                    f_b,
                    p.actuator.bearing_travel,
                );
                let v = &p.valve;
                let hold = (v.preload + v.spring_rate * 0.5 * (v.fill_overlap + v.dump_overlap))
                    / p.solenoid.force_constant;
                (
                    self.clip_current(hold),
                    x,
                    f_b / p.actuator.piston_area,
                    f_b,
                )
            }
        };
        let f_m = p.solenoid.force_constant * i_c;
        let x_v = self
            .valve
            .static_position(f_m)
            .clamp(-p.valve.stroke, p.valve.stroke);
        let x_c2 = self.plate.equilibrium(f_b);
        let (omega_e, omega_c2) = p.initial_speeds();
        let dl = self.driveline.coasting(omega_e, omega_c2);
        let n_c = self.plate.clamp_load(x_c2);
        let heat = self.thermal.initial();
        let friction = self.friction.faded(heat.surface);
        let friction = friction.as_ref().unwrap_or(&self.friction);
        let mut s = PlantState {
            t: 0.0,
            i_c,
            f_m,
            x_v,
            v_v: 0.0,
            q_1: 0.0,
            p_1: p_2,
            q_2: 0.0,
            p_2,
            x_c1,
            v_c1: 0.0,
            f_b,
            x_c2,
            v_c2: 0.0,
            n_c,
            mu: friction.mu(match sc.task {
                Task::Engagement => sc.slip_speed,
                _ => omega_e - omega_c2,
            }),
            t_c: 0.0,
            omega_e: dl.omega_e,
            omega_c2: dl.omega_c2,
            omega_g: dl.omega_g,
            omega_w: dl.omega_w,
            theta_cg: dl.theta_cg,
            theta_gw: dl.theta_gw,
            wheel_accel: 0.0,
            engine_work: 0.0,
            friction_loss: 0.0,
            damping_loss: 0.0,
            road_work: 0.0,
            line: self.line_model.equilibrium(p_2),
            temp_surface: heat.surface,
            temp_body: heat.body,
            heat_convected: 0.0,
            ..Default::default()
        };
        self.initial_engine(&mut s);
        s
    }

    /// The engine and TCU part of the initial state: held torque, or the map engine settled
    /// on the TCU's first request (with the governor's integral holding the idle speed when
    /// the engine starts there).
    fn initial_engine(&self, s: &mut PlantState) {
        if !self.engine.is_map() {
            let t = self.engine.held_torque();
            (s.t_e, s.t_req, s.t_air) = (t, t, t);
            return;
        }
        let mut tcu = TcuState::default();
        let request = self
            .tcu
            .request(&mut tcu, &self.tcu_input(s), &self.engine, 0.0);
        let idle = self.params.engine.idle_speed;
        let mut e = EngineState {
            governor: if (s.omega_e - idle).abs() < 1.0 {
                (-request).clamp(0.0, self.params.engine.idle_torque_max)
            } else {
                0.0
            },
            ..Default::default()
        };
        self.engine.control(&mut e, request, s.omega_e, 0.0);
        e.air = e.command;
        let delivered = if e.fuel_cut { -e.drag } else { e.air };
        s.t_e = delivered;
        s.t_req = request;
        s.t_air = e.air;
        s.fuel_cut = 0.0;
        s.governor = e.governor;
        s.tcu_lock_time = 0.0;
        s.tcu_since_lock = TcuState::default().since_lock;
        s.tcu_ramp_from = 0.0;
    }

    fn tcu_input(&self, s: &PlantState) -> TcuInput {
        TcuInput {
            t: s.t,
            slip: s.omega_e - s.omega_c2,
            clamp_load: s.n_c,
            omega_e: s.omega_e,
        }
    }

    /// Advances `s` by one control period with the coil current `i_c` \[A\] held (clipped to
    /// the range). `i_c` must be finite; the batch checks this before stepping.
    pub fn step(&self, s: &mut PlantState, i_c: f64) -> ChainStep {
        self.step_with(s, i_c, None)
    }

    /// [`PlantModel::step`] with an engine torque request \[N m\] that replaces the TCU's
    /// (the `coordinated` action); ignored by the held engine. `engine_request` must be finite.
    pub fn step_with(
        &self,
        s: &mut PlantState,
        i_c: f64,
        engine_request: Option<f64>,
    ) -> ChainStep {
        let i_c = self.clip_current(i_c);
        let mut w = Work::from_state(s, self);
        // The lining's fade at the surface temperature of the period's start.
        let faded = self.friction.faded(s.temp_surface);
        let friction = faded.as_ref().unwrap_or(&self.friction);
        let chain = if self.engine.is_map() {
            // The ECU and the TCU run once per period, on the state at its start.
            let mut tcu = TcuState {
                lock_time: s.tcu_lock_time,
                since_lock: s.tcu_since_lock,
                ramp_from: s.tcu_ramp_from,
            };
            let tcu_request = self.tcu.request(
                &mut tcu,
                &self.tcu_input(s),
                &self.engine,
                self.control_period,
            );
            let request = engine_request.unwrap_or(tcu_request);
            self.engine
                .control(&mut w.engine, request, s.omega_e, self.control_period);
            w.tcu = tcu;
            w.t_req = request;
            self.period::<true>(&mut w, i_c, friction)
        } else {
            self.period::<false>(&mut w, i_c, friction)
        };
        w.flush_tiny();
        // The lining heat, once per period, fed by the friction energy the driveline booked.
        let mut heat = ThermalState {
            surface: s.temp_surface,
            body: s.temp_body,
        };
        let convected = self
            .thermal
            .step(&mut heat, w.ledger.friction_loss - s.friction_loss);
        let heat_convected = s.heat_convected + convected;
        *s = w.into_state(s.t + self.control_period, i_c, self, friction);
        s.temp_surface = heat.surface;
        s.temp_body = heat.body;
        s.heat_convected = heat_convected;
        chain
    }

    /// The sub-steps of one period. The actuation chain (solenoid to plate) does not depend on
    /// the driveline, so when the first sub-step leaves it settled (every chain value moved by
    /// less than its [`SettleTolerance`]) it is held for the rest of the period and only the
    /// driveline and the engine are stepped, with the clamp load of the held plate.
    #[inline(always)]
    fn period<const MAP: bool>(&self, w: &mut Work, i_c: f64, friction: &Friction) -> ChainStep {
        let h = self.substep;
        let before = *w;
        self.advance::<MAP>(w, i_c, h, friction);
        let settled = self.substeps > 1
            && self
                .settle
                .as_ref()
                .is_some_and(|tol| w.chain_settled(&before, tol));
        if settled {
            let n_c = self.plate.clamp_load(w.plate.x);
            for _ in 1..self.substeps {
                self.advance_driveline::<MAP>(w, n_c, h, friction);
            }
            ChainStep::Held
        } else {
            for _ in 1..self.substeps {
                self.advance::<MAP>(w, i_c, h, friction);
            }
            ChainStep::Stepped
        }
    }

    /// One sub-step of length `h` (see the module docs for the scheme): the chain in signal
    /// order over `h/2`, then in reverse order with the adjoint steps over `h/2`.
    /// `MAP`: the map engine's torque response runs over each half step, and its delivered
    /// torque at the sub-step's midpoint drives both driveline halves; otherwise the torque is
    /// held.
    #[inline(always)]
    fn advance<const MAP: bool>(&self, w: &mut Work, i_c: f64, h: f64, friction: &Friction) {
        let p_0 = self.params.valve.tank_pressure;
        let t_e = self.first_engine_half::<MAP>(w);
        let h2 = 0.5 * h;
        w.omega_w_start = w.dl.omega_w;
        // Signal order.
        w.f_m = self.solenoid.step(w.f_m, i_c);
        w.spool = self.valve.step_spool(w.spool, w.f_m, w.p_1, h2);
        self.line_and_orifice(w);
        // The chamber with the bearing's velocity now, then (reverse pass) with the rest of
        // the volume the piston actually swept over the whole step.
        let (x_c1, swept) = (w.bearing.x, h2 * w.bearing.v);
        w.p_2 = self
            .actuator
            .step_chamber(w.p_2, w.q_2, x_c1, swept, h2, p_0);
        w.bearing = self.actuator.step_bearing(w.bearing, w.p_2, h2);
        w.plate = self.plate.step(w.plate, w.bearing.f_b, h2);
        let n_c = self.plate.clamp_load(w.plate.x);
        self.driveline
            .step(&mut w.dl, t_e, n_c, friction, h2, &mut w.ledger);
        // Reverse order, adjoint steps.
        self.driveline
            .step_adjoint(&mut w.dl, t_e, n_c, friction, h2, &mut w.ledger);
        w.plate = self.plate.step_adjoint(w.plate, w.bearing.f_b, h2);
        w.bearing = self.actuator.step_bearing_adjoint(w.bearing, w.p_2, h2);
        let rest = w.bearing.x - x_c1 - swept;
        w.p_2 = self
            .actuator
            .step_chamber(w.p_2, w.q_2, w.bearing.x, rest, h2, p_0);
        // The spool's adjoint step, split around the line so that the orifice sees the
        // end-of-step opening and the spool's end kick the end-of-step inlet pressure.
        w.spool = self.valve.drift_spool(w.spool, h2);
        self.line_and_orifice(w);
        w.spool = self.valve.kick_spool(w.spool, w.f_m, w.p_1, h2);
        w.f_m = self.solenoid.step(w.f_m, i_c);
        if MAP {
            self.engine.step(&mut w.engine);
        }
    }

    /// The engine over the first half sub-step: the delivered torque at the sub-step's midpoint
    /// (map engine), or the held torque.
    #[inline(always)]
    fn first_engine_half<const MAP: bool>(&self, w: &mut Work) -> f64 {
        if MAP {
            self.engine.step(&mut w.engine)
        } else {
            self.params.scenario.engine_torque
        }
    }

    /// [`PlantModel::advance`] with the actuation chain held at clamp load `n_c` \[N\]: the
    /// driveline and engine steps of a sub-step, in the same order.
    #[inline(always)]
    fn advance_driveline<const MAP: bool>(
        &self,
        w: &mut Work,
        n_c: f64,
        h: f64,
        friction: &Friction,
    ) {
        let t_e = self.first_engine_half::<MAP>(w);
        let h2 = 0.5 * h;
        w.omega_w_start = w.dl.omega_w;
        self.driveline
            .step(&mut w.dl, t_e, n_c, friction, h2, &mut w.ledger);
        self.driveline
            .step_adjoint(&mut w.dl, t_e, n_c, friction, h2, &mut w.ledger);
        if MAP {
            self.engine.step(&mut w.engine);
        }
    }

    /// The line over `h/2` with the valve's inlet flow solved implicitly against it (linear
    /// in time from its previous value).
    #[inline(always)]
    fn line_and_orifice(&self, w: &mut Work) {
        let pred = self.line.predict(&w.line, w.p_2, w.q_1);
        w.q_1 =
            self.valve
                .inlet_flow_implicit(w.spool.x, pred.inlet_pressure_free, pred.inlet_gain);
        (w.p_1, w.q_2) = self.line.finish(&pred, w.q_1, &mut w.line);
    }
}

/// The evolving values of one plant inside a control period.
#[derive(Debug, Clone, Copy)]
struct Work {
    f_m: f64,
    spool: SpoolState,
    line: LineState,
    p_1: f64,
    p_2: f64,
    q_1: f64,
    q_2: f64,
    bearing: BearingState,
    plate: PlateState,
    dl: DrivelineState,
    ledger: EnergyLedger,
    /// `ω_w` at the start of the last sub-step \[rad/s\].
    omega_w_start: f64,
    engine: EngineState,
    tcu: TcuState,
    t_req: f64,
}

impl Work {
    fn from_state(s: &PlantState, model: &PlantModel) -> Self {
        Self {
            f_m: s.f_m,
            spool: SpoolState { x: s.x_v, v: s.v_v },
            line: s.line,
            p_1: s.p_1,
            p_2: s.p_2,
            q_1: s.q_1,
            q_2: s.q_2,
            bearing: model.actuator.bearing(s.x_c1, s.v_c1, s.f_b),
            plate: PlateState {
                x: s.x_c2,
                v: s.v_c2,
            },
            dl: s.driveline(),
            ledger: s.ledger(),
            omega_w_start: s.omega_w,
            engine: EngineState {
                delivered: s.t_e,
                air: s.t_air,
                command: s.t_air,
                fuel_cut: s.fuel_cut > 0.5,
                governor: s.governor,
                drag: model.engine.drag(s.omega_e),
            },
            tcu: TcuState {
                lock_time: s.tcu_lock_time,
                since_lock: s.tcu_since_lock,
                ramp_from: s.tcu_ramp_from,
            },
            t_req: s.t_req,
        }
    }

    /// Whether no actuation-chain value moved from `before` by more than its tolerance.
    #[inline(always)]
    fn chain_settled(&self, before: &Work, tol: &SettleTolerance) -> bool {
        let still = |a: f64, b: f64, t: f64| (a - b).abs() <= t;
        let line = self
            .line
            .p
            .iter()
            .zip(&before.line.p)
            .all(|(&a, &b)| still(a, b, tol.line_p))
            && self
                .line
                .q
                .iter()
                .zip(&before.line.q)
                .all(|(&a, &b)| still(a, b, tol.line_q));
        still(self.f_m, before.f_m, tol.f_m)
            && still(self.spool.x, before.spool.x, tol.spool_x)
            && still(self.spool.v, before.spool.v, tol.spool_v)
            && still(self.q_1, before.q_1, tol.flow)
            && still(self.q_2, before.q_2, tol.flow)
            && still(self.p_1, before.p_1, tol.pressure)
            && still(self.p_2, before.p_2, tol.pressure)
            && still(self.bearing.x, before.bearing.x, tol.bearing_x)
            && still(self.bearing.v, before.bearing.v, tol.bearing_v)
            && still(self.bearing.f_b, before.bearing.f_b, tol.f_b)
            && still(self.plate.x, before.plate.x, tol.plate_x)
            && still(self.plate.v, before.plate.v, tol.plate_v)
            && line
    }

    /// Sets values below 1e-150 in magnitude to zero: decaying hydraulic states would
    /// otherwise sink into subnormal numbers, which cost ≈ 20× per operation, and nothing
    /// physical lives down there.
    fn flush_tiny(&mut self) {
        let flush = |x: &mut f64| {
            if x.abs() < 1e-150 {
                *x = 0.0;
            }
        };
        for x in self.line.p.iter_mut().chain(self.line.q.iter_mut()) {
            flush(x);
        }
        for x in [
            &mut self.spool.v,
            &mut self.p_1,
            &mut self.p_2,
            &mut self.q_1,
            &mut self.q_2,
            &mut self.bearing.x,
            &mut self.bearing.v,
            &mut self.bearing.f_b,
            &mut self.plate.v,
        ] {
            flush(x);
        }
    }

    /// The state at the end of the period; the outputs of the last sub-step (clamp load,
    /// clutch torque, wheel acceleration) are evaluated here, once.
    fn into_state(self, t: f64, i_c: f64, model: &PlantModel, friction: &Friction) -> PlantState {
        let dl = self.dl;
        let n_c = model.plate.clamp_load(self.plate.x);
        // The clutch torque of the end state: the law is continuous, and its implicit solution
        // in the stick band is the band law at the end-of-step slip.
        let slip = dl.omega_e - dl.omega_c2;
        let (t_e, t_req, t_air) = if model.engine.is_map() {
            (self.engine.delivered, self.t_req, self.engine.air)
        } else {
            let t = model.engine.held_torque();
            (t, t, t)
        };
        let t_c = friction.torque(slip, n_c, t_e);
        PlantState {
            t,
            i_c,
            f_m: self.f_m,
            x_v: self.spool.x,
            v_v: self.spool.v,
            q_1: self.q_1,
            p_1: self.p_1,
            q_2: self.q_2,
            p_2: self.p_2,
            x_c1: self.bearing.x,
            v_c1: self.bearing.v,
            f_b: self.bearing.f_b,
            x_c2: self.plate.x,
            v_c2: self.plate.v,
            n_c,
            mu: friction.mu(dl.omega_e - dl.omega_c2),
            t_c,
            omega_e: dl.omega_e,
            omega_c2: dl.omega_c2,
            omega_g: dl.omega_g,
            omega_w: dl.omega_w,
            theta_cg: dl.theta_cg,
            theta_gw: dl.theta_gw,
            wheel_accel: (dl.omega_w - self.omega_w_start) / model.substep,
            engine_work: self.ledger.engine_work,
            friction_loss: self.ledger.friction_loss,
            damping_loss: self.ledger.damping_loss,
            road_work: self.ledger.road_work,
            line: self.line,
            t_e,
            t_req,
            t_air,
            fuel_cut: if self.engine.fuel_cut { 1.0 } else { 0.0 },
            governor: self.engine.governor,
            tcu_lock_time: self.tcu.lock_time,
            tcu_since_lock: self.tcu.since_lock,
            tcu_ramp_from: self.tcu.ramp_from,
            // Set by the caller.
            temp_surface: 0.0,
            temp_body: 0.0,
            heat_convected: 0.0,
        }
    }
}

/// Smallest `x` in `[0, x_max]` where the continuous `f(x)` first reaches `target`
/// (scanned on a fine grid, refined by bisection); `x_max` if it never does.
fn first_crossing(f: impl Fn(f64) -> f64, target: f64, x_max: f64) -> f64 {
    const N: usize = 2000;
    let mut lo = 0.0;
    for k in 1..=N {
        let x = x_max * k as f64 / N as f64;
        if f(x) >= target {
            let mut hi = x;
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if f(mid) >= target {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            return hi;
        }
        lo = x;
    }
    x_max
}
