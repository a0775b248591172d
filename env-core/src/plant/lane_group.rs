//! Lane groups: `W` plants whose periods are stepped together, one per lane, and the
//! instruction set they are stepped with, chosen at run time.
//!
//! The plant's sub-step is generic code over [`Lanes`]; the compiler turns its
//! per-lane loops into vector instructions of the instruction set the calling function is
//! compiled for. The portable build targets SSE2 (two `f64` per instruction); on a CPU with
//! AVX2 the group's period runs in a copy compiled for it (four per instruction). Both compute
//! the same IEEE operations in the same order, so the results are bit for bit the same.

use super::model::{PeriodStart, PlantModel};
use super::settle::{ChainStep, SettleTolerance};
use super::state::PlantState;
use super::substep::{SubStep, Substeps};
use super::work::Work;
use crate::numeric::{Gather, LaneMask, Lanes};
use crate::parts::friction::Friction;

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
        let held = period(self, &mut work, i_c, &friction);
        for (l, start) in starts.iter_mut().enumerate() {
            start.work = Work::scatter(&work, l);
            models[l].end_period(&mut states[l], start);
        }
        std::array::from_fn(|l| ChainStep::from_held(held.lane(l)))
    }

    /// The sub-steps of the group's period (see [`SubStep::period`]); `#[inline(always)]` so
    /// that it is compiled for the instruction set of its caller ([`period`]).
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
