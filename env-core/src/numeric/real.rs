//! [`Real`]: a [`Number`] of one env or of lanes that also looks up the per-env tables
//! ([`Table`], [`TablePair`]) in the same way. Where every lane holds the same table, the lanes
//! look it up at once (the segment search per lane, the interpolation in lanes, the same
//! operations as one env's look-up).

use super::number::{Lanes, Number, PerLane};
use super::table::{one_segment_lanes, KeptSegments, Table, TablePair};
use std::fmt::Debug;

/// A [`Number`] that the plant's parts compute with: it also evaluates their tables.
pub trait Real: Number {
    /// What a pair look-up keeps for the next (one env: nothing).
    type KeptPair: Copy + Debug + Default;

    /// [`Table::eval`] per lane with the lane's own table.
    fn lookup(tables: &Self::Each<Table>, x: Self) -> Self;
    /// [`TablePair::eval`] per lane with the lane's own pair.
    #[inline(always)]
    fn lookup_pair(tables: &Self::Each<TablePair>, x: Self) -> (Self, Self) {
        Self::lookup_pair_kept(tables, x, &mut Self::KeptPair::default())
    }
    /// [`Real::lookup_pair`], reusing the segment values `kept` from the last look-up where
    /// every lane is in the same segment again (the same values and bits).
    fn lookup_pair_kept(
        tables: &Self::Each<TablePair>,
        x: Self,
        kept: &mut Self::KeptPair,
    ) -> (Self, Self);
}

impl Real for f64 {
    #[inline(always)]
    fn lookup(table: &Table, x: Self) -> Self {
        table.eval(x)
    }
    type KeptPair = ();
    #[inline(always)]
    fn lookup_pair_kept(pair: &TablePair, x: Self, _: &mut ()) -> (Self, Self) {
        pair.eval(x)
    }
}

/// `W` envs' look-ups, one per lane.
impl<const W: usize> Real for Lanes<W> {
    #[inline(always)]
    fn lookup(tables: &PerLane<Table, W>, x: Self) -> Self {
        match tables.shared() {
            Some(table) => table.eval_lanes(x),
            None => {
                // Lanes of their own one-segment tables (a randomised cushion spring): in lanes.
                let ends: [Option<[f64; 4]>; W] =
                    std::array::from_fn(|l| tables.lane(l).one_segment());
                if ends.iter().all(Option::is_some) {
                    let end = |i: usize| Self::from_fn(|l| ends[l].map_or(0.0, |e| e[i]));
                    one_segment_lanes([end(0), end(1), end(2), end(3)], x)
                } else {
                    Self::from_fn(|l| tables.lane(l).eval(x.0[l]))
                }
            }
        }
    }
    type KeptPair = KeptSegments<W>;
    #[inline(always)]
    fn lookup_pair_kept(
        pairs: &PerLane<TablePair, W>,
        x: Self,
        kept: &mut KeptSegments<W>,
    ) -> (Self, Self) {
        match pairs.shared() {
            Some(pair) => pair.eval_lanes_kept(x, kept),
            None => {
                let each: [(f64, f64); W] = std::array::from_fn(|l| pairs.lane(l).eval(x.0[l]));
                (Self::from_fn(|l| each[l].0), Self::from_fn(|l| each[l].1))
            }
        }
    }
}
