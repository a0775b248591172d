//! Per-env values gathered into the lanes of a group of envs and scattered back: the plant's
//! parts and states are generic over their number type, `X<f64>` for one env and
//! `X<Lanes<W>>` for `W` envs (`gather_fields!`).

use super::number::{LaneMask, Lanes};

/// Values of one env that gather into the lanes of `W` envs and scatter back.
pub trait Gather: Sized {
    /// The same value for `W` envs.
    type Lanes<const W: usize>;
    /// Lane `l` holds `each[l]`.
    fn gather<const W: usize>(each: [&Self; W]) -> Self::Lanes<W>;
    /// The value of lane `l`.
    fn scatter<const W: usize>(lanes: &Self::Lanes<W>, l: usize) -> Self;
}

impl Gather for f64 {
    type Lanes<const W: usize> = Lanes<W>;
    #[inline(always)]
    fn gather<const W: usize>(each: [&Self; W]) -> Lanes<W> {
        Lanes::from_fn(|l| *each[l])
    }
    #[inline(always)]
    fn scatter<const W: usize>(lanes: &Lanes<W>, l: usize) -> Self {
        lanes.0[l]
    }
}

impl Gather for bool {
    type Lanes<const W: usize> = LaneMask<W>;
    #[inline(always)]
    fn gather<const W: usize>(each: [&Self; W]) -> LaneMask<W> {
        LaneMask::from_fn(|l| *each[l])
    }
    #[inline(always)]
    fn scatter<const W: usize>(lanes: &LaneMask<W>, l: usize) -> Self {
        lanes.lane(l)
    }
}

impl<X: Gather, const M: usize> Gather for [X; M] {
    type Lanes<const W: usize> = [X::Lanes<W>; M];
    #[inline(always)]
    fn gather<const W: usize>(each: [&Self; W]) -> Self::Lanes<W> {
        std::array::from_fn(|i| X::gather(each.map(|e| &e[i])))
    }
    #[inline(always)]
    fn scatter<const W: usize>(lanes: &Self::Lanes<W>, l: usize) -> Self {
        std::array::from_fn(|i| X::scatter(&lanes[i], l))
    }
}

impl<A: Gather, B: Gather> Gather for (A, B) {
    type Lanes<const W: usize> = (A::Lanes<W>, B::Lanes<W>);
    #[inline(always)]
    fn gather<const W: usize>(each: [&Self; W]) -> Self::Lanes<W> {
        (A::gather(each.map(|e| &e.0)), B::gather(each.map(|e| &e.1)))
    }
    #[inline(always)]
    fn scatter<const W: usize>(lanes: &Self::Lanes<W>, l: usize) -> Self {
        (A::scatter(&lanes.0, l), B::scatter(&lanes.1, l))
    }
}

/// Implements [`Gather`] for a struct generic over its number type: `$name<f64>` gathers into
/// `$name<Lanes<W>>` field by field. Fields listed after `;` are per-env objects
/// ([`Number::Each`](super::number::Number::Each)): cloned into a [`PerLane`], and `scatter` clones lane `l`'s.
macro_rules! gather_fields {
    ($name:ident { $($field:ident),* $(,)? $(; $($each:ident),* $(,)?)? }) => {
        impl $crate::numeric::lanes::Gather for $name<f64> {
            type Lanes<const W: usize> = $name<$crate::numeric::number::Lanes<W>>;
            #[inline(always)]
            fn gather<const W: usize>(each: [&Self; W]) -> Self::Lanes<W> {
                $name {
                    $( $field: $crate::numeric::lanes::Gather::gather(each.map(|e| &e.$field)), )*
                    $($( $each: $crate::numeric::number::PerLane::new(each.map(|e| e.$each.clone())), )*)?
                }
            }
            #[inline(always)]
            fn scatter<const W: usize>(lanes: &Self::Lanes<W>, l: usize) -> Self {
                $name {
                    $( $field: $crate::numeric::lanes::Gather::scatter(&lanes.$field, l), )*
                    $($( $each: lanes.$each.lane(l).clone(), )*)?
                }
            }
        }
    };
}
pub(crate) use gather_fields;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numeric::number::Number;

    #[test]
    fn gather_and_scatter_are_inverse() {
        let each = [[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]];
        let lanes = <[f64; 2]>::gather([&each[0], &each[1], &each[2]]);
        assert_eq!(lanes[1].0, [2.0, 4.0, 6.0]);
        for (l, e) in each.iter().enumerate() {
            assert_eq!(<[f64; 2]>::scatter(&lanes, l), *e);
        }
        let mask = LaneMask::<3>::from_fn(|l| l != 1);
        assert!(mask.lane(0) && !mask.lane(1) && mask.lane(2));
        assert!(Lanes::<3>::any(mask) && !Lanes::<3>::all(mask) && Lanes::<3>::all(!!mask | !mask));
    }
}
