//! Proportional solenoid, docs/MODEL.md eq. 6: `ḟ_m = (K_fc·i_c − f_m)/τ_c`.
//!
//! Linear and first order: stepped exactly with the current held over the sub-step.

use crate::declare::{parameters, range};
use crate::numeric::{gather_fields, Real};

parameters! {
    /// Solenoid: `ḟ_m = (K_fc·i_c − f_m)/τ_c`.
    pub struct SolenoidParams {
        /// `K_fc` \[N/A\], force constant. Default 13 (R: 0 A puts the spool on its dump stop,
        /// 0.75 A near centre, 1.5 A on its fill stop).
        force_constant: f64 = 13.0, "R",
            range(1.0, 130.0, "N/A", "default 13; proportional solenoids of 1-100 N/A");
        /// `τ_c` \[s\], time constant of the coil force. Default 5e-3 (R).
        time_constant: f64 = 5e-3, "R",
            range(5e-4, 5e-2, "s", "default 5e-3; coil force lags of 1-20 ms");
        /// `r` \[Ω\], coil resistance (reported, used for the drive voltage). Default 7 (S).
        resistance: f64 = 7.0, "S",
            range(0.5, 70.0, "Ω", "default 7; 12 V coils of 1-50 Ω");
        /// Lower end of the current range \[A\]. Default 0 (R).
        current_min: f64 = 0.0, "R",
            range(-5.0, 5.0, "A", "default 0; proportional valves run 0-3 A");
        /// Upper end of the current range \[A\]. Default 1.5 (R).
        current_max: f64 = 1.5, "R",
            range(-5.0, 5.0, "A", "default 1.5; proportional valves run 0-3 A");
    }
    relations(s, v) {
        if s.current_max <= s.current_min {
            v.broken("current_max", s.current_max, "must exceed current_min");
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
