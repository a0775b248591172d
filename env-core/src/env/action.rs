//! The action map: how an action in `[-1, 1]` (`[-action_bound, action_bound]` in residual
//! mode) becomes a coil current, and back (for the baseline policies that drive a
//! direct-mode environment).

use super::config::{ActionMode, EnvConfig};
use crate::parts::solenoid::SolenoidParams;

/// Maps actions to coil currents for one plant's current range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActionMap {
    mode: ActionMode,
    current_min: f64,
    current_max: f64,
    residual_scale: f64,
    /// Bound of the action's first entry (`action_bound`; 1 outside the residual mode).
    bound: f64,
}

impl ActionMap {
    /// The map of `config` on a plant whose solenoid is `solenoid`.
    pub fn new(config: &EnvConfig, solenoid: &SolenoidParams) -> Self {
        Self {
            mode: config.action_mode,
            current_min: solenoid.current_min,
            current_max: solenoid.current_max,
            residual_scale: config.residual_scale,
            bound: config.action_bound,
        }
    }

    /// The pedal position in \[0, 1\] of a coordinated action's second entry (clipped to
    /// `[-1, 1]`).
    #[inline]
    pub fn pedal(action: f64) -> f64 {
        0.5 * (action + 1.0)
    }

    /// The coil current \[A\] commanded by `action` (already clipped to its bounds); `base` is
    /// the residual baseline's current \[A\] (ignored in direct mode). Direct:
    /// `i_min + (a + 1)/2·(i_max − i_min)`; residual: `base + residual_scale·a`. The plant
    /// clips the current to its range.
    #[inline]
    pub fn current(&self, action: f64, base: f64) -> f64 {
        match self.mode {
            ActionMode::Direct | ActionMode::Coordinated => {
                self.current_min + 0.5 * (action + 1.0) * (self.current_max - self.current_min)
            }
            ActionMode::Residual => base + self.residual_scale * action,
        }
    }

    /// The action that commands `current` \[A\] (the inverse of [`ActionMap::current`]),
    /// clipped to the action's bounds.
    pub fn action(&self, current: f64, base: f64) -> f64 {
        let a = match self.mode {
            ActionMode::Direct | ActionMode::Coordinated => {
                2.0 * (current - self.current_min) / (self.current_max - self.current_min) - 1.0
            }
            ActionMode::Residual if self.residual_scale > 0.0 => {
                (current - base) / self.residual_scale
            }
            ActionMode::Residual => 0.0,
        };
        a.clamp(-self.bound, self.bound)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::params::Params;

    #[test]
    fn action_inverts_current() {
        let p = Params::default();
        for mode in [ActionMode::Direct, ActionMode::Residual] {
            let config = EnvConfig {
                action_mode: mode,
                ..Default::default()
            };
            let map = ActionMap::new(&config, &p.solenoid);
            for a in [-1.0, -0.3, 0.0, 0.7, 1.0] {
                let i = map.current(a, 0.6);
                assert!((map.action(i, 0.6) - a).abs() < 1e-12, "{mode:?} {a}");
            }
        }
        let direct = ActionMap::new(&EnvConfig::default(), &p.solenoid);
        assert_eq!(direct.current(-1.0, f64::NAN), p.solenoid.current_min);
        assert_eq!(direct.current(1.0, f64::NAN), p.solenoid.current_max);
        assert_eq!(direct.action(1e3, f64::NAN), 1.0);
    }

    #[test]
    fn a_wide_residual_bound_clips_the_inverse_there() {
        let p = Params::default();
        let config = EnvConfig {
            action_mode: ActionMode::Residual,
            residual_scale: 0.005,
            action_bound: 10.0,
            ..Default::default()
        };
        let map = ActionMap::new(&config, &p.solenoid);
        assert!((map.current(10.0, 0.6) - 0.65).abs() < 1e-12);
        assert!((map.action(0.63, 0.6) - 6.0).abs() < 1e-9);
        assert_eq!(map.action(0.9, 0.6), 10.0);
        assert_eq!(map.action(0.3, 0.6), -10.0);
    }
}
