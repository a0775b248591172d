//! The values a control period evolves, of one plant or of a lane group.

use crate::numeric::{gather_fields, Real};
use crate::parts::actuator::BearingState;
use crate::parts::driveline::{DrivelineState, EnergyLedger};
use crate::parts::engine::EngineState;
use crate::parts::line::LineState;
use crate::parts::plate::PlateState;
use crate::parts::valve::SpoolState;

/// The evolving values of one plant (`T = f64`) or of a lane group inside a control period.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Work<T: Real = f64> {
    pub(super) f_m: T,
    pub(super) spool: SpoolState<T>,
    pub(super) line: LineState<T>,
    pub(super) p_1: T,
    pub(super) p_2: T,
    pub(super) q_1: T,
    pub(super) q_2: T,
    pub(super) bearing: BearingState<T>,
    pub(super) plate: PlateState<T>,
    pub(super) dl: DrivelineState<T>,
    pub(super) ledger: EnergyLedger<T>,
    /// `ω_w` at the start of the last sub-step \[rad/s\].
    pub(super) omega_w_start: T,
    pub(super) engine: EngineState<T>,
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

impl Work {
    /// Sets values below 1e-150 in magnitude to zero: decaying hydraulic states would
    /// otherwise sink into subnormal numbers, which cost ≈ 20× per operation, and nothing
    /// physical lives down there.
    pub(super) fn flush_tiny(&mut self) {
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
}
