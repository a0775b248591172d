//! The scenario's starting state of a plant: the actuator at rest in its initial position
//! ([`InitialActuator`]), the driveline coasting, the engine and the TCU settled.

use super::model::PlantModel;
use super::state::PlantState;
use crate::parts::engine::EngineState;
use crate::parts::tcu::TcuState;
use crate::scenario::task::{InitialActuator, Start};

impl PlantModel {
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
            mu: friction.mu(match sc.task.preset().start {
                Start::Given => sc.slip_speed,
                Start::Shift { .. } | Start::Standstill => omega_e - omega_c2,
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
