//! Proportional solenoid, docs/MODEL.md eq. 6: `ḟ_m = (K_fc·i_c − f_m)/τ_c`.
//!
//! Linear and first order: stepped exactly with the current held over the sub-step.

use crate::numeric::{gather_fields, Real};
use serde::{Deserialize, Serialize};

/// Solenoid: `ḟ_m = (K_fc·i_c − f_m)/τ_c`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolenoidParams {
    /// `K_fc` \[N/A\], force constant. Default 13 (R: 0 A puts the spool on its dump stop,
    /// 0.75 A near centre, 1.5 A on its fill stop).
    pub force_constant: f64,
    /// `τ_c` \[s\], time constant of the coil force. Default 5e-3 (R).
    pub time_constant: f64,
    /// `r` \[Ω\], coil resistance (reported, used for the drive voltage). Default 7 (S).
    pub resistance: f64,
    /// Lower end of the current range \[A\]. Default 0 (R).
    pub current_min: f64,
    /// Upper end of the current range \[A\]. Default 1.5 (R).
    pub current_max: f64,
}

impl Default for SolenoidParams {
    fn default() -> Self {
        Self {
            force_constant: 13.0,
            time_constant: 5e-3,
            resistance: 7.0,
            current_min: 0.0,
            current_max: 1.5,
        }
    }
}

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
