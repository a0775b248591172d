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
//! Multi-rate: the driveline and the engine are stepped with `H = k·h` (default `k = 2`,
//! `numerics.max_driveline_substep`), after the `k` chain sub-steps they span, under the mean of
//! those sub-steps' clamp loads; the chain does not depend on them, so nothing else passes
//! between the two, and `k = 1` is the single-rate scheme bit for bit. Against `k = 1` no
//! signal moves by more than 0.035 % of its range (`tests/convergence.rs`); the step saves 10 %
//! of the instructions per env-step.
//!
//! Settled chain: the actuation chain (solenoid to plate) does not depend on the driveline, so
//! when a period's first sub-step moves none of its values by more than
//! `numerics.settle_tolerance` times the value's observation scale, the chain is held for the
//! rest of the period and only the driveline and engine are stepped ([`ChainStep::Held`]);
//! decided from the period's start state alone, so independent of thread count and layout.
//!
//! Lanes: the sub-step ([`SubStep`]) is generic over [`Real`], so one source steps one env
//! (`f64`) or a group of envs in lanes ([`Lanes`], see [`crate::lanes`]); each lane's result
//! is bit for bit the env's alone. The batch steps whole groups in lanes (`LaneGroup`), the
//! rest one by one.
//!
//! Values below 1e-150 are flushed to zero after each period ([`PlantModel::step`]):
//! decaying hydraulic states would otherwise sink into subnormal numbers, ≈ 20× slower.

use crate::actuator::{Actuator, BearingState};
use crate::driveline::{Driveline, DrivelineState, EnergyLedger};
use crate::engine::{Engine, EngineState, TorqueLag};
use crate::error::{Error, Result};
use crate::friction::Friction;
use crate::lanes::{gather_fields, Gather, LaneMask, Lanes, Real};
use crate::line::{LineModel, LineState, LineStep};
use crate::params::{EngineModel, InitialActuator, Params, Task, MAX_LINE_MODES};
use crate::plate::{Plate, PlateState};
use crate::solenoid::Solenoid;
use crate::tcu::{Tcu, TcuInput, TcuState};
use crate::thermal::{Thermal, ThermalState};
use crate::valve::{SpoolState, Valve};
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicU64, Ordering};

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
    /// `ω̇_w` \[rad/s²\], wheel acceleration over the last driveline sub-step `H`.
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
#[derive(Debug, Clone)]
pub struct PlantModel {
    params: Params,
    /// The parts stepped in every sub-step.
    sub: SubStep,
    line_model: LineModel,
    friction: Friction,
    engine: Engine,
    tcu: Tcu,
    thermal: Thermal,
    control_period: f64,
    substeps: Substeps,
    settle: Option<SettleTolerance>,
    /// Tells apart models built separately (a lane group caches its models' parts, see
    /// [`LaneGroup`]); clones share it, being the same model.
    id: u64,
}

/// Equal parameters and control period: everything else derives from them.
impl PartialEq for PlantModel {
    fn eq(&self, other: &Self) -> bool {
        self.params == other.params && self.control_period == other.control_period
    }
}

/// The parts of a plant stepped in every sub-step, with the sub-step's constants: of one env
/// (`T = f64`) or of a lane group ([`Lanes`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SubStep<T: Real = f64> {
    solenoid: Solenoid<T>,
    valve: Valve<T>,
    line: LineStep<T>,
    actuator: Actuator<T>,
    plate: Plate<T>,
    driveline: Driveline<T>,
    torque_lag: TorqueLag<T>,
    /// `p_0` \[Pa\], the chamber's floor.
    tank_pressure: T,
    /// `T_e` \[N m\] of the held engine (`scenario.engine_torque`).
    held_torque: T,
    /// `h` \[s\], the actuation chain's sub-step.
    substep: T,
    /// `H = k·h` \[s\], the driveline's and the engine's sub-step.
    driveline_substep: T,
    /// `1/k` \[-\]: weight of each chain sub-step's clamp load in the driveline's.
    chain_weight: T,
}
gather_fields!(SubStep {
    solenoid,
    valve,
    line,
    actuator,
    plate,
    driveline,
    torque_lag,
    tank_pressure,
    held_torque,
    substep,
    driveline_substep,
    chain_weight,
});

/// Whether a period stepped the actuation chain in every sub-step or held it after the first
/// (see [`NumericsParams::settle_tolerance`](crate::params::NumericsParams::settle_tolerance)).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChainStep {
    /// Stepped in every sub-step.
    Stepped,
    /// Settled: stepped in the first sub-step only, then held.
    Held,
}

impl ChainStep {
    fn from_held(held: bool) -> Self {
        if held {
            ChainStep::Held
        } else {
            ChainStep::Stepped
        }
    }
}

/// Largest change over one sub-step of each actuation-chain value at which the chain counts as
/// settled: `numerics.settle_tolerance` times the value's observation scale.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SettleTolerance<T = f64> {
    f_m: T,
    spool_x: T,
    spool_v: T,
    flow: T,
    pressure: T,
    bearing_x: T,
    bearing_v: T,
    f_b: T,
    plate_x: T,
    plate_v: T,
    line_p: T,
    line_q: T,
}
gather_fields!(SettleTolerance {
    f_m,
    spool_x,
    spool_v,
    flow,
    pressure,
    bearing_x,
    bearing_v,
    f_b,
    plate_x,
    plate_v,
    line_p,
    line_q,
});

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
        let substeps = Substeps::new(substeps, h, params.numerics.max_driveline_substep);
        let big_h = h * substeps.per_driveline as f64;
        let line_model = LineModel::new(&params.fluid, &params.line);
        let engine = Engine::new(&params, 0.5 * big_h);
        static NEXT_ID: AtomicU64 = AtomicU64::new(0);
        Self {
            sub: SubStep {
                solenoid: Solenoid::new(&params.solenoid, 0.5 * h),
                valve: Valve::new(&params.valve, &params.fluid),
                line: line_model.discretise(0.5 * h),
                actuator: Actuator::new(&params.actuator, &params.fluid),
                plate: Plate::new(&params.plate, params.actuator.lever_ratio),
                driveline: Driveline::new(&params),
                torque_lag: engine.lag().clone(),
                tank_pressure: params.valve.tank_pressure,
                held_torque: engine.held_torque(),
                substep: h,
                driveline_substep: big_h,
                chain_weight: 1.0 / substeps.per_driveline as f64,
            },
            line_model,
            friction: Friction::new(&params.friction),
            engine,
            tcu: Tcu::new(&params),
            thermal: Thermal::new(&params.thermal, control_period),
            control_period,
            substeps,
            settle: SettleTolerance::new(params.numerics.settle_tolerance),
            id: NEXT_ID.fetch_add(1, Ordering::Relaxed),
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
    /// Sub-step `h` \[s\] of the actuation chain.
    pub fn substep(&self) -> f64 {
        self.sub.substep
    }
    /// Sub-step `H` \[s\] of the driveline and the engine (a multiple of `h`).
    pub fn driveline_substep(&self) -> f64 {
        self.sub.driveline_substep
    }
    /// The valve.
    pub fn valve(&self) -> &Valve {
        &self.sub.valve
    }
    /// The line's continuous model.
    pub fn line_model(&self) -> &LineModel {
        &self.line_model
    }
    /// The actuator.
    pub fn actuator(&self) -> &Actuator {
        &self.sub.actuator
    }
    /// The plate.
    pub fn plate(&self) -> &Plate {
        &self.sub.plate
    }
    /// The friction law.
    pub fn friction(&self) -> &Friction {
        &self.friction
    }
    /// The driveline.
    pub fn driveline(&self) -> &Driveline {
        &self.sub.driveline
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
                self.sub.actuator.belleville(0.0).1,
            ),
            InitialActuator::Open => {
                let x = p.actuator.bearing_travel;
                (
                    p.solenoid.current_max,
                    x,
                    p.valve.supply_pressure,
                    self.sub.actuator.belleville(x).0,
                )
            }
            InitialActuator::KissPoint => {
                // Approached from open (moving −x), the bearing rests on the disengage curve
                // where the plate just touches: c_r·f_bc(x) = f_cu(x_kiss), first crossing.
                let f_b =
                    self.sub.plate.cushion(p.plate.contact_position()) / p.actuator.lever_ratio;
                let x = first_crossing(
                    |x| self.sub.actuator.belleville(x).1,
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
            .sub
            .valve
            .static_position(f_m)
            .clamp(-p.valve.stroke, p.valve.stroke);
        let x_c2 = self.sub.plate.equilibrium(f_b);
        let (omega_e, omega_c2) = p.initial_speeds();
        let dl = self.sub.driveline.coasting(omega_e, omega_c2);
        let n_c = self.sub.plate.clamp_load(x_c2);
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
        let mut start = PeriodStart::default();
        self.begin_period(s, i_c, engine_request, &mut start);
        let friction = start.friction.as_ref().unwrap_or(&self.friction);
        let held = self.sub.period_of(
            self.engine.is_map(),
            &mut start.work,
            start.i_c,
            friction,
            self.substeps,
            self.settle.as_ref(),
        );
        self.end_period(s, &mut start);
        ChainStep::from_held(held)
    }

    /// What a period starts from: the clipped current, the values the sub-steps evolve, the
    /// lining's fade at the surface temperature of the period's start, and (map engine) the
    /// ECU and TCU run once on the state at the period's start.
    fn begin_period(
        &self,
        s: &PlantState,
        i_c: f64,
        engine_request: Option<f64>,
        start: &mut PeriodStart,
    ) {
        // Written in place: a start is ≈ 600 bytes, and each move of it is a copy.
        start.work = Work::from_state(s, self);
        start.tcu = TcuState {
            lock_time: s.tcu_lock_time,
            since_lock: s.tcu_since_lock,
            ramp_from: s.tcu_ramp_from,
        };
        start.t_req = s.t_req;
        if self.engine.is_map() {
            let tcu_request = self.tcu.request(
                &mut start.tcu,
                &self.tcu_input(s),
                &self.engine,
                self.control_period,
            );
            start.t_req = engine_request.unwrap_or(tcu_request);
            self.engine.control(
                &mut start.work.engine,
                start.t_req,
                s.omega_e,
                self.control_period,
            );
        }
        start.i_c = self.clip_current(i_c);
        start.friction = self.friction.faded(s.temp_surface);
    }

    /// Completes the period of `start` (its work stepped): the lining heat, once per period,
    /// fed by the friction energy the driveline booked, and the end state.
    fn end_period(&self, s: &mut PlantState, start: &mut PeriodStart) {
        let work = &mut start.work;
        work.flush_tiny();
        let friction = start.friction.as_ref().unwrap_or(&self.friction);
        let mut heat = ThermalState {
            surface: s.temp_surface,
            body: s.temp_body,
        };
        let convected = self
            .thermal
            .step(&mut heat, work.ledger.friction_loss - s.friction_loss);
        let heat_convected = s.heat_convected + convected;
        let t = s.t + self.control_period;
        *s = work.end_state(t, start.i_c, self, friction, start.tcu, start.t_req);
        s.temp_surface = heat.surface;
        s.temp_body = heat.body;
        s.heat_convected = heat_convected;
    }
}

/// The start of one env's control period (see [`PlantModel::begin_period`]).
#[derive(Default)]
struct PeriodStart {
    i_c: f64,
    work: Work<f64>,
    /// The faded law, or `None` where the lining does not fade (the model's law).
    friction: Option<Friction>,
    tcu: TcuState,
    t_req: f64,
}

impl<T: Real> SubStep<T> {
    /// [`SubStep::period`] for the map engine (`map`) or the held one.
    #[inline(always)]
    fn period_of(
        &self,
        map: bool,
        w: &mut Work<T>,
        i_c: T,
        friction: &Friction<T>,
        substeps: Substeps,
        settle: Option<&SettleTolerance<T>>,
    ) -> T::Mask {
        if map {
            self.period::<true>(w, i_c, friction, substeps, settle)
        } else {
            self.period::<false>(w, i_c, friction, substeps, settle)
        }
    }

    /// The sub-steps of one period; returns where the chain was held.
    ///
    /// Multi-rate: the actuation chain (solenoid to plate) takes `n` sub-steps `h`, the
    /// driveline and the engine `n/k` sub-steps `H = k·h` ([`Substeps`]), each under the mean of
    /// the clamp loads of the `k` chain sub-steps it spans. The chain does not depend on the
    /// driveline, so nothing else passes between them.
    ///
    /// Where the first sub-step leaves the chain settled (every chain value moved by less
    /// than its [`SettleTolerance`]) it is held for the rest of the period, with the clamp
    /// load of the held plate. In a lane group where only some lanes settled, every lane's
    /// chain is stepped and the settled ones are put back: each lane gets what it would get
    /// alone.
    #[inline(always)]
    fn period<const MAP: bool>(
        &self,
        w: &mut Work<T>,
        i_c: T,
        friction: &Friction<T>,
        substeps: Substeps,
        settle: Option<&SettleTolerance<T>>,
    ) -> T::Mask {
        // The Belleville look-ups' segments, kept from one to the next within the period.
        let kept = &mut T::KeptPair::default();
        w.bearing = self.actuator.banded(w.bearing, kept);
        let before = *w;
        let first = self.advance_chain(w, i_c, kept);
        let held = match settle {
            Some(tol) if substeps.chain > 1 => w.chain_settled(&before, tol),
            _ => T::Mask::default(),
        };
        let n_c_held = self.plate.clamp_load(w.plate.x);
        // Each driveline sub-step `j` takes the mean of its `k` chain sub-steps' clamp loads
        // (the first of the period stepped already), summed in the same order on every path,
        // so that a lane gets the same bits whichever path its group takes. Three loops, not
        // one loop over a closure that picks the path: that form is not inlined into the lane
        // period and cost 65 % more instructions per env-step (callgrind, `count_steps`).
        let (k, windows) = (
            substeps.per_driveline,
            substeps.chain / substeps.per_driveline,
        );
        if T::all(held) {
            for j in 0..windows {
                let mut sum = if j == 0 { first } else { n_c_held };
                for _ in 1..k {
                    sum += n_c_held;
                }
                self.advance_driveline::<MAP>(w, sum * self.chain_weight, friction);
            }
        } else if T::any(held) {
            for j in 0..windows {
                let mut sum = if j == 0 {
                    first
                } else {
                    self.advance_chain_where(w, i_c, held, n_c_held, kept)
                };
                for _ in 1..k {
                    sum += self.advance_chain_where(w, i_c, held, n_c_held, kept);
                }
                self.advance_driveline::<MAP>(w, sum * self.chain_weight, friction);
            }
        } else {
            for j in 0..windows {
                let mut sum = if j == 0 {
                    first
                } else {
                    self.advance_chain(w, i_c, kept)
                };
                for _ in 1..k {
                    sum += self.advance_chain(w, i_c, kept);
                }
                self.advance_driveline::<MAP>(w, sum * self.chain_weight, friction);
            }
        }
        held
    }

    /// One sub-step `h` of the actuation chain (see the module docs for the scheme): in signal
    /// order over `h/2`, then in reverse order with the adjoint steps over `h/2`. Returns the
    /// clamp load after the first plate half, the sub-step's midpoint value. `kept`: the
    /// Belleville look-ups' segments ([`Real::lookup_pair_kept`]).
    #[inline(always)]
    fn advance_chain(&self, w: &mut Work<T>, i_c: T, kept: &mut T::KeptPair) -> T {
        let p_0 = self.tank_pressure;
        let h2 = T::splat(0.5) * self.substep;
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
        w.bearing = self.actuator.step_bearing(w.bearing, w.p_2, h2, kept);
        w.plate = self.plate.step(w.plate, w.bearing.f_b, h2);
        let n_c = self.plate.clamp_load(w.plate.x);
        // Reverse order, adjoint steps.
        w.plate = self.plate.step_adjoint(w.plate, w.bearing.f_b, h2);
        w.bearing = self
            .actuator
            .step_bearing_adjoint(w.bearing, w.p_2, h2, kept);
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
        n_c
    }

    /// [`SubStep::advance_chain`] of the lanes not `held`; the `held` ones keep their chain and
    /// give clamp load `n_c_held`.
    #[inline(always)]
    fn advance_chain_where(
        &self,
        w: &mut Work<T>,
        i_c: T,
        held: T::Mask,
        n_c_held: T,
        kept: &mut T::KeptPair,
    ) -> T {
        let chain = *w;
        let n_c = self.advance_chain(w, i_c, kept);
        w.hold_chain(held, &chain);
        T::select(held, n_c_held, n_c)
    }

    /// The engine over the first half sub-step: the delivered torque at the sub-step's midpoint
    /// (map engine), or the held torque.
    #[inline(always)]
    fn first_engine_half<const MAP: bool>(&self, w: &mut Work<T>) -> T {
        if MAP {
            self.torque_lag.step(&mut w.engine)
        } else {
            self.held_torque
        }
    }

    /// One sub-step `H` of the driveline and the engine under clamp load `n_c` \[N\]: the
    /// driveline's kick-drift over `H/2`, then its adjoint, both under the engine's delivered
    /// torque at the sub-step's midpoint (`MAP`: the torque response runs over each half step;
    /// otherwise the torque is held).
    #[inline(always)]
    fn advance_driveline<const MAP: bool>(&self, w: &mut Work<T>, n_c: T, friction: &Friction<T>) {
        let t_e = self.first_engine_half::<MAP>(w);
        let h2 = T::splat(0.5) * self.driveline_substep;
        w.omega_w_start = w.dl.omega_w;
        self.driveline
            .step(&mut w.dl, t_e, n_c, friction, h2, &mut w.ledger);
        self.driveline
            .step_adjoint(&mut w.dl, t_e, n_c, friction, h2, &mut w.ledger);
        if MAP {
            self.torque_lag.step(&mut w.engine);
        }
    }

    /// The line over `h/2` with the valve's inlet flow solved implicitly against it (linear
    /// in time from its previous value).
    #[inline(always)]
    fn line_and_orifice(&self, w: &mut Work<T>) {
        let pred = self.line.predict(&mut w.line, w.p_2, w.q_1);
        w.q_1 =
            self.valve
                .inlet_flow_implicit(w.spool.x, pred.inlet_pressure_free, pred.inlet_gain);
        (w.p_1, w.q_2) = self.line.finish(&pred, w.q_1, &mut w.line);
    }
}

/// The evolving values of one plant (`T = f64`) or of a lane group inside a control period.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Work<T: Real = f64> {
    f_m: T,
    spool: SpoolState<T>,
    line: LineState<T>,
    p_1: T,
    p_2: T,
    q_1: T,
    q_2: T,
    bearing: BearingState<T>,
    plate: PlateState<T>,
    dl: DrivelineState<T>,
    ledger: EnergyLedger<T>,
    /// `ω_w` at the start of the last sub-step \[rad/s\].
    omega_w_start: T,
    engine: EngineState<T>,
}
gather_fields!(Work {
    f_m,
    spool,
    line,
    p_1,
    p_2,
    q_1,
    q_2,
    bearing,
    plate,
    dl,
    ledger,
    omega_w_start,
    engine,
});

impl<T: Real> Work<T> {
    /// Where no actuation-chain value moved from `before` by more than its tolerance.
    #[inline(always)]
    fn chain_settled(&self, before: &Self, tol: &SettleTolerance<T>) -> T::Mask {
        let still = |a: T, b: T, t: T| (a - b).abs().le(t);
        let mut settled = still(self.f_m, before.f_m, tol.f_m)
            & still(self.spool.x, before.spool.x, tol.spool_x)
            & still(self.spool.v, before.spool.v, tol.spool_v)
            & still(self.q_1, before.q_1, tol.flow)
            & still(self.q_2, before.q_2, tol.flow)
            & still(self.p_1, before.p_1, tol.pressure)
            & still(self.p_2, before.p_2, tol.pressure)
            & still(self.bearing.x, before.bearing.x, tol.bearing_x)
            & still(self.bearing.v, before.bearing.v, tol.bearing_v)
            & still(self.bearing.f_b, before.bearing.f_b, tol.f_b)
            & still(self.plate.x, before.plate.x, tol.plate_x)
            & still(self.plate.v, before.plate.v, tol.plate_v);
        for i in 0..MAX_LINE_MODES {
            settled = settled
                & still(self.line.p[i], before.line.p[i], tol.line_p)
                & still(self.line.q[i], before.line.q[i], tol.line_q);
        }
        settled
    }

    /// Puts the actuation chain of the `held` lanes back to `chain`'s.
    #[inline(always)]
    fn hold_chain(&mut self, held: T::Mask, chain: &Self) {
        let keep = |now: &mut T, then: T| *now = T::select(held, then, *now);
        keep(&mut self.f_m, chain.f_m);
        keep(&mut self.spool.x, chain.spool.x);
        keep(&mut self.spool.v, chain.spool.v);
        for i in 0..MAX_LINE_MODES {
            keep(&mut self.line.p[i], chain.line.p[i]);
            keep(&mut self.line.q[i], chain.line.q[i]);
        }
        keep(&mut self.p_1, chain.p_1);
        keep(&mut self.p_2, chain.p_2);
        keep(&mut self.q_1, chain.q_1);
        keep(&mut self.q_2, chain.q_2);
        self.bearing = chain.bearing.select_where(held, self.bearing);
        keep(&mut self.plate.x, chain.plate.x);
        keep(&mut self.plate.v, chain.plate.v);
    }
}

impl Work {
    fn from_state(s: &PlantState, model: &PlantModel) -> Self {
        // The unused modes start each period at exact zero: a lane group does not step them
        // (`LineStep`), so whatever a state held there must not reach one env's sums alone.
        let mut line = s.line;
        for i in model.line_model.modes..MAX_LINE_MODES {
            (line.p[i], line.q[i]) = (0.0, 0.0);
        }
        Self {
            f_m: s.f_m,
            spool: SpoolState { x: s.x_v, v: s.v_v },
            line,
            p_1: s.p_1,
            p_2: s.p_2,
            q_1: s.q_1,
            q_2: s.q_2,
            // Banded at the period's start (`SubStep::period`): in a lane group with the
            // group's table, which the sub-steps keep in the L1 cache, not each env's own.
            bearing: BearingState::unbanded(s.x_c1, s.v_c1, s.f_b),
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
        }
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
    fn end_state(
        &self,
        t: f64,
        i_c: f64,
        model: &PlantModel,
        friction: &Friction,
        tcu: TcuState,
        t_req: f64,
    ) -> PlantState {
        let dl = self.dl;
        let n_c = model.sub.plate.clamp_load(self.plate.x);
        // The clutch torque of the end state: the law is continuous, and its implicit solution
        // in the stick band is the band law at the end-of-step slip.
        let slip = dl.omega_e - dl.omega_c2;
        let (t_e, t_req, t_air) = if model.engine.is_map() {
            (self.engine.delivered, t_req, self.engine.air)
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
            wheel_accel: (dl.omega_w - self.omega_w_start) / model.sub.driveline_substep,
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
            tcu_lock_time: tcu.lock_time,
            tcu_since_lock: tcu.since_lock,
            tcu_ramp_from: tcu.ramp_from,
            // Set by the caller.
            temp_surface: 0.0,
            temp_body: 0.0,
            heat_convected: 0.0,
        }
    }
}

/// Parts of `W` plants (one per lane) whose periods can be stepped together: the same number
/// of sub-steps, engine model and settling rule. Built from the models and kept by the batch
/// until one of them is replaced.
#[derive(Debug, Clone)]
pub(crate) struct LaneGroup<const W: usize> {
    sub: SubStep<Lanes<W>>,
    settle: Option<SettleTolerance<Lanes<W>>>,
    substeps: Substeps,
    map: bool,
    ids: [u64; W],
}

impl<const W: usize> LaneGroup<W> {
    /// The group of `models`, or `None` if they cannot share their sub-steps.
    pub(crate) fn new(models: [&PlantModel; W]) -> Option<Self> {
        let first = models[0];
        let alike = models.iter().all(|m| {
            m.substeps == first.substeps
                && m.engine.is_map() == first.engine.is_map()
                && m.settle.is_some() == first.settle.is_some()
        });
        if !alike {
            return None;
        }
        let settle = first
            .settle
            .is_some()
            .then(|| SettleTolerance::gather(models.map(|m| m.settle.as_ref().expect("alike"))));
        Some(Self {
            sub: SubStep::gather(models.map(|m| &m.sub)),
            settle,
            substeps: first.substeps,
            map: first.engine.is_map(),
            ids: models.map(|m| m.id),
        })
    }

    /// Whether the group was built from exactly these models.
    pub(crate) fn is_of(&self, models: [&PlantModel; W]) -> bool {
        models.iter().zip(&self.ids).all(|(m, &id)| m.id == id)
    }

    /// [`PlantModel::step_with`] of lane `l`'s model on `states[l]` for every lane, the
    /// sub-steps in lanes. The models must be the group's ([`LaneGroup::is_of`]).
    pub(crate) fn step(
        &self,
        models: [&PlantModel; W],
        states: &mut [PlantState; W],
        currents: [f64; W],
        engine_requests: [Option<f64>; W],
    ) -> [ChainStep; W] {
        // Filled in place: `array::from_fn` of the starts moved each one ≈ 5 times (callgrind).
        let mut starts: [PeriodStart; W] = std::array::from_fn(|_| PeriodStart::default());
        for (l, start) in starts.iter_mut().enumerate() {
            models[l].begin_period(&states[l], currents[l], engine_requests[l], start);
        }
        let mut work = Work::gather(starts.each_ref().map(|p| &p.work));
        let i_c = Lanes::from_fn(|l| starts[l].i_c);
        let friction = Friction::gather(std::array::from_fn(|l| {
            starts[l].friction.as_ref().unwrap_or(&models[l].friction)
        }));
        let held = crate::simd::period(self, &mut work, i_c, &friction);
        for (l, start) in starts.iter_mut().enumerate() {
            start.work = Work::scatter(&work, l);
            models[l].end_period(&mut states[l], start);
        }
        std::array::from_fn(|l| ChainStep::from_held(held.lane(l)))
    }

    /// The sub-steps of the group's period (see [`SubStep::period`]); `#[inline(always)]` so
    /// that it is compiled for the instruction set of its caller (`crate::simd`).
    #[inline(always)]
    pub(crate) fn period(
        &self,
        work: &mut Work<Lanes<W>>,
        i_c: Lanes<W>,
        friction: &Friction<Lanes<W>>,
    ) -> LaneMask<W> {
        self.sub.period_of(
            self.map,
            work,
            i_c,
            friction,
            self.substeps,
            self.settle.as_ref(),
        )
    }
}

/// Sub-steps per control period: `n` of the actuation chain (`h = T/n`) and `k` chain
/// sub-steps per driveline sub-step (`H = k·h`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Substeps {
    /// `n`.
    chain: usize,
    /// `k`, a divisor of `n`.
    per_driveline: usize,
}

impl Substeps {
    /// `n` chain sub-steps of `h` \[s\]; `k` the largest divisor of `n` with
    /// `k·h ≤ max_driveline_substep` (at least 1), so that the period holds a whole number of
    /// driveline sub-steps.
    fn new(n: usize, h: f64, max_driveline_substep: f64) -> Self {
        // A relative margin, so that `max_driveline_substep = 2·max_substep` gives `k = 2`
        // despite the rounding of `h = T/n`.
        let most = (max_driveline_substep * (1.0 + 1e-9) / h).floor().max(1.0);
        let per_driveline = (1..=n)
            .rev()
            .find(|&k| n % k == 0 && k as f64 <= most)
            .unwrap_or(1);
        Self {
            chain: n,
            per_driveline,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_driveline_substep_is_the_largest_divisor_within_its_bound() {
        let k = |n: usize, max: f64| Substeps::new(n, 1e-3 / n as f64, max).per_driveline;
        // 40 × 25 µs: 2·h and 4·h despite the rounding of h; 1.1·(4·h) still 4 (5 ∤ 40 → 5).
        assert_eq!(k(40, 5e-5), 2);
        assert_eq!(k(40, 1e-4), 4);
        assert_eq!(k(40, 1.1e-4), 4);
        assert_eq!(k(40, 1.25e-4), 5);
        // At or below h: the single-rate scheme.
        assert_eq!(k(40, 2.5e-5), 1);
        assert_eq!(k(40, 1e-7), 1);
        // The period holds whole driveline sub-steps: 30 sub-steps take 3 for 4; a prime, 1.
        assert_eq!(k(30, 4.0 * 1e-3 / 30.0), 3);
        assert_eq!(k(7, 1e-3), 7);
        assert_eq!(k(7, 6.0 * 1e-3 / 7.0), 1);
        // One sub-step per period.
        assert_eq!(k(1, 1.0), 1);
    }

    #[test]
    fn the_model_steps_the_driveline_at_its_substep() {
        let m = PlantModel::new(Params::default(), 1e-3).unwrap();
        assert_eq!(
            m.substeps,
            Substeps {
                chain: 40,
                per_driveline: 2
            }
        );
        assert!((m.driveline_substep() - 2.0 * m.substep()).abs() < 1e-18);
    }
}
