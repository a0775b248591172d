//! The instruction set the lane groups are stepped with, chosen at run time.
//!
//! The plant's sub-step is generic code over [`crate::lanes::Lanes`]; the compiler turns its
//! per-lane loops into vector instructions of the instruction set the calling function is
//! compiled for. The portable build targets SSE2 (two `f64` per instruction); on a CPU with
//! AVX2 the group's period runs in a copy compiled for it (four per instruction). Both compute
//! the same IEEE operations in the same order, so the results are bit for bit the same.

use crate::friction::Friction;
use crate::lanes::{LaneMask, Lanes};
use crate::plant::{LaneGroup, Work};

/// Envs per lane group: one AVX2 register of `f64`.
pub(crate) const LANES: usize = 4;

/// The sub-steps of one period of `group` (see `SubStep::period`), in the widest instruction
/// set this CPU has.
pub(crate) fn period<const W: usize>(
    group: &LaneGroup<W>,
    work: &mut Work<Lanes<W>>,
    i_c: Lanes<W>,
    friction: &Friction<Lanes<W>>,
) -> LaneMask<W> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, the only feature `period_avx2` is compiled for.
        return unsafe { period_avx2(group, work, i_c, friction) };
    }
    group.period(work, i_c, friction)
}

/// [`period`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn period_avx2<const W: usize>(
    group: &LaneGroup<W>,
    work: &mut Work<Lanes<W>>,
    i_c: Lanes<W>,
    friction: &Friction<Lanes<W>>,
) -> LaneMask<W> {
    group.period(work, i_c, friction)
}
