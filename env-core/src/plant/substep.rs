//! The integrator: one sub-step of the actuation chain and of the driveline, and the sub-steps
//! of a control period (the scheme of the module docs of `crate::plant`).

use super::settle::SettleTolerance;
use super::work::Work;
use crate::numeric::{gather_fields, Real};
use crate::parts::actuator::Actuator;
use crate::parts::driveline::Driveline;
use crate::parts::engine::TorqueLag;
use crate::parts::friction::Friction;
use crate::parts::line::LineStep;
use crate::parts::plate::Plate;
use crate::parts::solenoid::Solenoid;
use crate::parts::valve::Valve;

/// The parts of a plant stepped in every sub-step, with the sub-step's constants: of one env
/// (`T = f64`) or of a lane group ([`Lanes`](crate::numeric::Lanes)).
#[derive(Debug, Clone, PartialEq)]
pub struct SubStep<T: Real = f64> {
    pub(super) solenoid: Solenoid<T>,
    pub(super) valve: Valve<T>,
    pub(super) line: LineStep<T>,
    pub(super) actuator: Actuator<T>,
    pub(super) plate: Plate<T>,
    pub(super) driveline: Driveline<T>,
    pub(super) torque_lag: TorqueLag<T>,
    /// `p_0` \[Pa\], the chamber's floor.
    pub(super) tank_pressure: T,
    /// `T_e` \[N m\] of the held engine (`scenario.engine_torque`).
    pub(super) held_torque: T,
    /// `h` \[s\], the actuation chain's sub-step.
    pub(super) substep: T,
    /// `H = k·h` \[s\], the driveline's and the engine's sub-step.
    pub(super) driveline_substep: T,
    /// `1/k` \[-\]: weight of each chain sub-step's clamp load in the driveline's.
    pub(super) chain_weight: T,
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

impl<T: Real> SubStep<T> {
    /// [`SubStep::period`] for the map engine (`map`) or the held one.
    #[inline(always)]
    pub(super) fn period_of(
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

/// Sub-steps per control period: `n` of the actuation chain (`h = T/n`) and `k` chain
/// sub-steps per driveline sub-step (`H = k·h`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Substeps {
    /// `n`.
    pub(super) chain: usize,
    /// `k`, a divisor of `n`.
    pub(super) per_driveline: usize,
}

impl Substeps {
    /// `n` chain sub-steps of `h` \[s\]; `k` the largest divisor of `n` with
    /// `k·h ≤ max_driveline_substep` (at least 1), so that the period holds a whole number of
    /// driveline sub-steps.
    pub(super) fn new(n: usize, h: f64, max_driveline_substep: f64) -> Self {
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
}
