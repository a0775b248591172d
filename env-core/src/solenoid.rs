//! Proportional solenoid, docs/MODEL.md eq. 6: `ḟ_m = (K_fc·i_c − f_m)/τ_c`.
//!
//! Linear and first order: stepped exactly with the current held over the sub-step.

use crate::lanes::{gather_fields, Real};
use crate::params::SolenoidParams;

/// The solenoid discretised for one sub-step, of one env (`T = f64`) or of a lane group.
#[derive(Debug, Clone, PartialEq)]
pub struct Solenoid<T = f64> {
    /// `K_fc` \[N/A\].
    pub force_constant: T,
    /// `exp(−h/τ_c)` for the sub-step `h`.
    decay: T,
}
gather_fields!(Solenoid {
    force_constant,
    decay
});

impl Solenoid {
    /// Discretises for sub-step `h` \[s\].
    pub fn new(p: &SolenoidParams, h: f64) -> Self {
        Self {
            force_constant: p.force_constant,
            decay: (-h / p.time_constant).exp(),
        }
    }
}

impl<T: Real> Solenoid<T> {
    /// Exact step of `f_m` \[N\] under a constant current `i_c` \[A\].
    #[inline(always)]
    pub fn step(&self, f_m: T, i_c: T) -> T {
        let target = self.force_constant * i_c;
        target + (f_m - target) * self.decay
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_exponential() {
        let p = SolenoidParams::default();
        let s = Solenoid::new(&p, 1e-4);
        let mut f = 0.0;
        for _ in 0..50 {
            f = s.step(f, 1.0);
        }
        let exact = p.force_constant * (1.0 - (-5e-3f64 / p.time_constant).exp());
        assert!((f - exact).abs() < 1e-12);
    }
}
