//! Numbers of one env (`f64`) or of a group of envs stepped by the same instructions
//! ([`Lanes`]).
//!
//! The plant's sub-step is written once, generic over [`Real`](super::real::Real) (a
//! [`Number`] that also looks up tables), and runs either for one env or for `W` envs at a
//! time, one env per lane. Every operation of [`Lanes`] is the `f64` operation applied to each
//! lane in the same order (IEEE 754 add, multiply, divide, square root, min/max, sign), and
//! nothing is fused or reassociated, so a lane's result is bit for bit the result of the same
//! env stepped alone: the results do not depend on the lane width, the grouping of envs or the
//! thread count. A branch of the plant becomes a [`Number::select`]: both sides are computed
//! and a mask picks one per lane. Per-env objects that are not numbers (a table of the
//! Belleville force, the cushion spring) are held once per lane ([`Number::Each`]).
//!
//! The lanes are plain arrays; the compiler turns their per-lane loops into vector
//! instructions (checked in the generated code, BENCHMARKS.md), for the widest instruction
//! set the CPU offers when the caller is compiled for it (see `crate::plant::lane_group`).

use std::fmt::Debug;
use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, MulAssign, Neg, Not, Sub, SubAssign};

/// A number of one env (`f64`) or of `W` envs at a time ([`Lanes`]).
pub trait Number:
    Copy
    + Debug
    + Default
    + PartialEq
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    /// One truth value per env.
    type Mask: Copy
        + Debug
        + Default
        + BitAnd<Output = Self::Mask>
        + BitOr<Output = Self::Mask>
        + Not<Output = Self::Mask>;
    /// One `X` per env (a table, for example).
    type Each<X: Clone + Debug + PartialEq + SameBits>: Clone + Debug + PartialEq;

    /// Envs per value: 1 for `f64`, `W` for [`Lanes<W>`].
    const WIDTH: usize;

    /// The same value in every lane.
    fn splat(v: f64) -> Self;
    /// `f64::max` per lane.
    fn max(self, other: Self) -> Self;
    /// `f64::min` per lane.
    fn min(self, other: Self) -> Self;
    /// `f64::abs` per lane.
    fn abs(self) -> Self;
    /// `f64::sqrt` per lane.
    fn sqrt(self) -> Self;
    /// `f64::signum` per lane.
    fn signum(self) -> Self;
    /// `f64::copysign` per lane.
    fn copysign(self, sign: Self) -> Self;
    /// `lo` below `lo`, `hi` above `hi`, else the value (NaN stays NaN), per lane.
    fn clamp(self, lo: Self, hi: Self) -> Self;
    /// `self < other` per lane.
    fn lt(self, other: Self) -> Self::Mask;
    /// `self <= other` per lane.
    fn le(self, other: Self) -> Self::Mask;
    /// `self > other` per lane.
    fn gt(self, other: Self) -> Self::Mask;
    /// `self >= other` per lane.
    fn ge(self, other: Self) -> Self::Mask;
    /// `self == other` per lane.
    fn eq(self, other: Self) -> Self::Mask;
    /// `if mask { a } else { b }` per lane.
    fn select(mask: Self::Mask, a: Self, b: Self) -> Self;
    /// Whether the mask holds in any lane.
    fn any(mask: Self::Mask) -> bool;
    /// Whether the mask holds in every lane.
    fn all(mask: Self::Mask) -> bool;
}

/// [`Number::clamp`] of one value: `f64::clamp` without its check of the bounds (the plant's
/// bounds are ordered by validation).
#[inline(always)]
fn clamp(x: f64, lo: f64, hi: f64) -> f64 {
    let mut x = x;
    if x < lo {
        x = lo;
    }
    if x > hi {
        x = hi;
    }
    x
}

impl Number for f64 {
    const WIDTH: usize = 1;
    type Mask = bool;
    type Each<X: Clone + Debug + PartialEq + SameBits> = X;

    #[inline(always)]
    fn splat(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        f64::max(self, other)
    }
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        f64::min(self, other)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn signum(self) -> Self {
        f64::signum(self)
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        f64::copysign(self, sign)
    }
    #[inline(always)]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        clamp(self, lo, hi)
    }
    #[inline(always)]
    fn lt(self, other: Self) -> bool {
        self < other
    }
    #[inline(always)]
    fn le(self, other: Self) -> bool {
        self <= other
    }
    #[inline(always)]
    fn gt(self, other: Self) -> bool {
        self > other
    }
    #[inline(always)]
    fn ge(self, other: Self) -> bool {
        self >= other
    }
    #[inline(always)]
    fn eq(self, other: Self) -> bool {
        self == other
    }
    #[inline(always)]
    fn select(mask: bool, a: Self, b: Self) -> Self {
        if mask {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn any(mask: bool) -> bool {
        mask
    }
    #[inline(always)]
    fn all(mask: bool) -> bool {
        mask
    }
}

/// `W` envs' values of one quantity, one per lane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lanes<const W: usize>(pub [f64; W]);

/// `W` envs' objects of one kind (a table, say), one per lane, and whether they are all the
/// same (then a look-up can run for every lane at once).
#[derive(Debug, Clone, PartialEq)]
pub struct PerLane<X, const W: usize> {
    items: [X; W],
    shared: bool,
}

/// Whether two per-env objects are the same bit for bit (`-0.0` and `0.0` differ): then lanes
/// holding them may share one look-up and still compute what each env computes alone.
pub trait SameBits {
    /// `false` unless the type says how to tell (its lanes then never share).
    fn same_bits(&self, _other: &Self) -> bool {
        false
    }
}

impl<X: SameBits, const W: usize> PerLane<X, W> {
    /// Lane `l` holds `items[l]`.
    pub fn new(items: [X; W]) -> Self {
        let shared = items.iter().all(|x| x.same_bits(&items[0]));
        Self { items, shared }
    }

    /// Lane `l`'s object.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> &X {
        &self.items[l]
    }

    /// The object of every lane, where they are all the same.
    #[inline(always)]
    pub(crate) fn shared(&self) -> Option<&X> {
        self.shared.then(|| &self.items[0])
    }
}

/// `W` envs' truth values, one per lane, each all bits set (true) or none: the form of a
/// vector compare's result, so that a select is a blend and `&`, `|`, `!` are bit operations.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LaneMask<const W: usize>([u64; W]);

impl<const W: usize> LaneMask<W> {
    /// `f(lane)` in each lane.
    #[inline(always)]
    pub fn from_fn(mut f: impl FnMut(usize) -> bool) -> Self {
        Self(std::array::from_fn(|l| u64::from(f(l)).wrapping_neg()))
    }

    /// Lane `l`'s truth value.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> bool {
        self.0[l] != 0
    }
}

impl<const W: usize> Default for Lanes<W> {
    #[inline(always)]
    fn default() -> Self {
        Self([0.0; W])
    }
}

impl<const W: usize> Default for LaneMask<W> {
    #[inline(always)]
    fn default() -> Self {
        Self([0; W])
    }
}

impl<const W: usize> Lanes<W> {
    /// `f(lane)` in each lane.
    #[inline(always)]
    pub fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        Self(std::array::from_fn(f))
    }
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        Self::from_fn(|l| f(self.0[l]))
    }
    #[inline(always)]
    fn zip(self, other: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Self::from_fn(|l| f(self.0[l], other.0[l]))
    }
    #[inline(always)]
    fn test(self, other: Self, f: impl Fn(f64, f64) -> bool) -> LaneMask<W> {
        LaneMask::from_fn(|l| f(self.0[l], other.0[l]))
    }
}

macro_rules! lane_op {
    ($op:ident, $method:ident, $assign:ident, $assign_method:ident) => {
        impl<const W: usize> $op for Lanes<W> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, other: Self) -> Self {
                self.zip(other, |a, b| $op::$method(a, b))
            }
        }
        impl<const W: usize> $assign for Lanes<W> {
            #[inline(always)]
            fn $assign_method(&mut self, other: Self) {
                *self = $op::$method(*self, other);
            }
        }
    };
}
lane_op!(Add, add, AddAssign, add_assign);
lane_op!(Sub, sub, SubAssign, sub_assign);
lane_op!(Mul, mul, MulAssign, mul_assign);

impl<const W: usize> Div for Lanes<W> {
    type Output = Self;
    #[inline(always)]
    fn div(self, other: Self) -> Self {
        self.zip(other, |a, b| a / b)
    }
}

impl<const W: usize> Neg for Lanes<W> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|a| -a)
    }
}

impl<const W: usize> BitAnd for LaneMask<W> {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, other: Self) -> Self {
        Self(std::array::from_fn(|l| self.0[l] & other.0[l]))
    }
}

impl<const W: usize> BitOr for LaneMask<W> {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, other: Self) -> Self {
        Self(std::array::from_fn(|l| self.0[l] | other.0[l]))
    }
}

impl<const W: usize> Not for LaneMask<W> {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        Self(std::array::from_fn(|l| !self.0[l]))
    }
}

impl<const W: usize> Number for Lanes<W> {
    const WIDTH: usize = W;
    type Mask = LaneMask<W>;
    type Each<X: Clone + Debug + PartialEq + SameBits> = PerLane<X, W>;

    #[inline(always)]
    fn splat(v: f64) -> Self {
        Self([v; W])
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        self.zip(other, f64::max)
    }
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        self.zip(other, f64::min)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        self.map(f64::abs)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }
    #[inline(always)]
    fn signum(self) -> Self {
        self.map(f64::signum)
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        self.zip(sign, f64::copysign)
    }
    #[inline(always)]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        Self::from_fn(|l| clamp(self.0[l], lo.0[l], hi.0[l]))
    }
    #[inline(always)]
    fn lt(self, other: Self) -> LaneMask<W> {
        self.test(other, |a, b| a < b)
    }
    #[inline(always)]
    fn le(self, other: Self) -> LaneMask<W> {
        self.test(other, |a, b| a <= b)
    }
    #[inline(always)]
    fn gt(self, other: Self) -> LaneMask<W> {
        self.test(other, |a, b| a > b)
    }
    #[inline(always)]
    fn ge(self, other: Self) -> LaneMask<W> {
        self.test(other, |a, b| a >= b)
    }
    #[inline(always)]
    fn eq(self, other: Self) -> LaneMask<W> {
        self.test(other, |a, b| a == b)
    }
    #[inline(always)]
    fn select(mask: LaneMask<W>, a: Self, b: Self) -> Self {
        // `a` where the mask is set, `b` elsewhere: exactly one of them. Read from the sign
        // bit (the mask has all bits or none), the form LLVM turns into one blend
        // (`vblendvpd`) rather than the and/andnot/or of a bitwise select.
        Self::from_fn(|l| {
            if (mask.0[l] as i64) < 0 {
                a.0[l]
            } else {
                b.0[l]
            }
        })
    }
    #[inline(always)]
    fn any(mask: LaneMask<W>) -> bool {
        mask.0.iter().fold(0, |any, &m| any | m) != 0
    }
    #[inline(always)]
    fn all(mask: LaneMask<W>) -> bool {
        mask.0.iter().fold(u64::MAX, |all, &m| all & m) != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every operation of the lanes gives, in each lane, the bits of the one-env operation,
    /// including at the edges (signed zeros, infinities, NaN).
    #[test]
    fn lanes_compute_what_one_env_computes() {
        let values = [
            0.0,
            -0.0,
            1.5,
            -2.25,
            1e-300,
            -7e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            3.0,
            1e-3,
            -1e5,
        ];
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
        for shift in 0..values.len() {
            let a = Lanes::<4>::from_fn(|l| values[(l + shift) % values.len()]);
            let b = Lanes::<4>::from_fn(|l| values[(3 * l + 2 * shift + 1) % values.len()]);
            let c = Lanes::<4>::from_fn(|l| values[(5 * l + shift + 4) % values.len()]);
            type Case = (Lanes<4>, fn(f64, f64) -> f64);
            let cases: [Case; 8] = [
                (a + b, |x, y| x + y),
                (a - b, |x, y| x - y),
                (a * b, |x, y| x * y),
                (a / b, |x, y| x / y),
                (Number::max(a, b), |x, y| Number::max(x, y)),
                (Number::min(a, b), |x, y| Number::min(x, y)),
                (Number::copysign(a, b), |x, y| Number::copysign(x, y)),
                (Number::select(a.lt(b), a, b), |x, y| {
                    Number::select(x < y, x, y)
                }),
            ];
            for (k, (lanes, one)) in cases.iter().enumerate() {
                for l in 0..4 {
                    assert!(same(lanes.0[l], one(a.0[l], b.0[l])), "op {k} lane {l}");
                }
            }
            let last = Number::select(a.ge(b) | a.eq(c), b, a);
            for l in 0..4 {
                let one = if a.0[l] >= b.0[l] || a.0[l] == c.0[l] {
                    b.0[l]
                } else {
                    a.0[l]
                };
                assert!(same(last.0[l], one), "mask lane {l}");
                assert!(same(a.abs().0[l], a.0[l].abs()));
                assert!(same(a.sqrt().0[l], a.0[l].sqrt()));
                assert!(same(a.signum().0[l], a.0[l].signum()));
                let (lo, hi) = (b.0[l].min(c.0[l]), b.0[l].max(c.0[l]));
                let clamped = a.clamp(Lanes::splat(lo), Lanes::splat(hi));
                assert!(same(clamped.0[l], Number::clamp(a.0[l], lo, hi)));
                assert!(same((-a).0[l], -a.0[l]));
            }
        }
    }
}
