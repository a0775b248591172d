//! Settled-chain detection: when a period's first sub-step leaves the actuation chain still,
//! the chain is held for the rest of the period (`numerics.settle_tolerance`).

use super::state::{PlantState, LINE_MODE_UNITS};
use super::work::Work;
use crate::numeric::{gather_fields, Real};
use crate::parts::line::MAX_LINE_MODES;

/// Whether a period stepped the actuation chain in every sub-step or held it after the first
/// (see [`NumericsParams::settle_tolerance`](crate::scenario::params::NumericsParams::settle_tolerance)).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChainStep {
    /// Stepped in every sub-step.
    Stepped,
    /// Settled: stepped in the first sub-step only, then held.
    Held,
}

impl ChainStep {
    pub(super) fn from_held(held: bool) -> Self {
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
pub(crate) struct SettleTolerance<T = f64> {
    pub(super) f_m: T,
    pub(super) spool_x: T,
    pub(super) spool_v: T,
    pub(super) flow: T,
    pub(super) pressure: T,
    pub(super) bearing_x: T,
    pub(super) bearing_v: T,
    pub(super) f_b: T,
    pub(super) plate_x: T,
    pub(super) plate_v: T,
    pub(super) line_p: T,
    pub(super) line_q: T,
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
    pub(super) fn new(relative: f64) -> Option<Self> {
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

impl<T: Real> Work<T> {
    /// Where no actuation-chain value moved from `before` by more than its tolerance.
    #[inline(always)]
    pub(super) fn chain_settled(&self, before: &Self, tol: &SettleTolerance<T>) -> T::Mask {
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
    pub(super) fn hold_chain(&mut self, held: T::Mask, chain: &Self) {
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
