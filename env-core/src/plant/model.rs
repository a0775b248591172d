//! [`PlantModel`]: one plant's parameters and everything derived from them for a control
//! period, and the period's step around the sub-steps (`super::substep`).

use super::settle::{ChainStep, SettleTolerance};
use super::state::PlantState;
use super::substep::{SubStep, Substeps};
use super::work::Work;
use crate::error::{Error, Result};
use crate::parts::actuator::{Actuator, BearingState};
use crate::parts::driveline::Driveline;
use crate::parts::engine::{Engine, EngineState};
use crate::parts::friction::Friction;
use crate::parts::line::{LineModel, MAX_LINE_MODES};
use crate::parts::plate::Plate;
use crate::parts::solenoid::Solenoid;
use crate::parts::tcu::{Tcu, TcuInput, TcuState};
use crate::parts::thermal::{Thermal, ThermalState};
use crate::parts::valve::Valve;
use crate::scenario::params::Params;
use std::sync::atomic::{AtomicU64, Ordering};

/// One plant: its parameters and everything derived from them for a given control period.
#[derive(Debug, Clone)]
pub struct PlantModel {
    pub(super) params: Params,
    /// The parts stepped in every sub-step.
    pub(super) sub: SubStep,
    pub(super) line_model: LineModel,
    pub(super) friction: Friction,
    pub(super) engine: Engine,
    pub(super) tcu: Tcu,
    pub(super) thermal: Thermal,
    pub(super) control_period: f64,
    pub(super) substeps: Substeps,
    pub(super) settle: Option<SettleTolerance>,
    /// Tells apart models built separately (a lane group caches its models' parts, see
    /// [`LaneGroup`]); clones share it, being the same model.
    pub(super) id: u64,
}

/// Equal parameters and control period: everything else derives from them.
impl PartialEq for PlantModel {
    fn eq(&self, other: &Self) -> bool {
        self.params == other.params && self.control_period == other.control_period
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
        let engine = Engine::new(&params.engine, params.scenario.engine_torque, 0.5 * big_h);
        static NEXT_ID: AtomicU64 = AtomicU64::new(0);
        Self {
            sub: SubStep {
                solenoid: Solenoid::new(&params.solenoid, 0.5 * h),
                valve: Valve::new(&params.valve, &params.fluid),
                line: line_model.discretise(0.5 * h),
                actuator: Actuator::new(&params.actuator, &params.fluid),
                plate: Plate::new(&params.plate, params.actuator.lever_ratio),
                driveline: Driveline::new(&params.driveline, params.overall_ratio()),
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
            tcu: Tcu::new(
                &params.tcu,
                params.scenario.demand,
                params.scenario.demand_rise_time,
            ),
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

    /// What the TCU reads of a state.
    pub(super) fn tcu_input(&self, s: &PlantState) -> TcuInput {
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
    pub(super) fn begin_period(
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
    pub(super) fn end_period(&self, s: &mut PlantState, start: &mut PeriodStart) {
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

impl Work {
    pub(super) fn from_state(s: &PlantState, model: &PlantModel) -> Self {
        let mut w = Self {
            // Banded at the period's start (`SubStep::period`): in a lane group with the
            // group's table, which the sub-steps keep in the L1 cache, not each env's own.
            bearing: BearingState::unbanded(s.x_c1, s.v_c1, s.f_b),
            line: s.line,
            omega_w_start: s.omega_w,
            engine: EngineState {
                delivered: s.t_e,
                air: s.t_air,
                command: s.t_air,
                fuel_cut: s.fuel_cut > 0.5,
                drag: model.engine.drag(s.omega_e),
                ..Default::default()
            },
            ..Default::default()
        };
        s.store(&mut w);
        // The unused modes start each period at exact zero: a lane group does not step them
        // (`LineStep`), so whatever a state held there must not reach one env's sums alone.
        for i in model.line_model.modes..MAX_LINE_MODES {
            (w.line.p[i], w.line.q[i]) = (0.0, 0.0);
        }
        w
    }

    /// The state at the end of the period; the outputs of the last sub-step (clamp load,
    /// clutch torque, wheel acceleration) are evaluated here, once.
    pub(super) fn end_state(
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
        let mut s = PlantState {
            t,
            i_c,
            n_c,
            mu: friction.mu(dl.omega_e - dl.omega_c2),
            t_c,
            wheel_accel: (dl.omega_w - self.omega_w_start) / model.sub.driveline_substep,
            line: self.line,
            t_e,
            t_req,
            t_air,
            fuel_cut: if self.engine.fuel_cut { 1.0 } else { 0.0 },
            tcu_lock_time: tcu.lock_time,
            tcu_since_lock: tcu.since_lock,
            tcu_ramp_from: tcu.ramp_from,
            // The temperatures and the heat are set by the caller.
            ..Default::default()
        };
        s.load(self);
        s
    }
}

/// The start of one env's control period (see [`PlantModel::begin_period`]).
#[derive(Default)]
pub(crate) struct PeriodStart {
    pub(super) i_c: f64,
    pub(super) work: Work<f64>,
    /// The faded law, or `None` where the lining does not fade (the model's law).
    pub(super) friction: Option<Friction>,
    pub(super) tcu: TcuState,
    pub(super) t_req: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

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
