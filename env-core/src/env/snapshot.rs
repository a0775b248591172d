//! Snapshots: the complete, serialisable state of a [`VecEnv`](super::VecEnv).

use super::config::EnvConfig;
use super::slot::SlotState;
use crate::error::{Error, Result};
use crate::plant::batch::BatchSnapshot;
use serde::{Deserialize, Serialize};

/// Complete, serialisable state of a [`VecEnv`](super::VecEnv) (see
/// [`VecEnv::snapshot`](super::VecEnv::snapshot)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnvSnapshot {
    /// The configuration of the env it was taken from (a restore requires the same).
    pub config: EnvConfig,
    /// Plants and their states.
    pub batch: BatchSnapshot,
    pub(crate) slots: Vec<SlotSnapshot>,
}

/// One env: its episode state and its controller's (opaque to the env).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct SlotSnapshot {
    pub state: SlotState,
    pub controller: serde_json::Value,
}

impl EnvSnapshot {
    /// Number of envs.
    pub fn num_envs(&self) -> usize {
        self.slots.len()
    }

    /// JSON text (floats round-trip exactly).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("snapshot serialises")
    }

    /// Checks each env's episode state as a new state would be before a restore into an env
    /// of `config` with observations of `dim` entries: observations of `dim` finite entries,
    /// finite returns, actions in `[-1, 1]`, an episode length the time limit allows, a
    /// sensor history no longer than the delay keeps, finite metrics sampled every control
    /// period. A named error (`snapshot.env[i].<field>`), never a silently wrong state.
    pub(crate) fn check_slots(&self, config: &EnvConfig, dim: usize) -> Result<()> {
        let max_length = (config.time_limit / config.control_period).ceil() + 1.0;
        for (i, slot) in self.slots.iter().enumerate() {
            let st = &slot.state;
            let field = |f: &str| format!("snapshot.env[{i}].{f}");
            for (name, obs) in [("obs", &st.obs), ("final_obs", &st.final_obs)] {
                if obs.len() != dim {
                    return Err(Error::input(
                        field(name),
                        format!("has {} entries, the observation has {dim}", obs.len()),
                    ));
                }
                if let Some(k) = obs.iter().position(|x| !x.is_finite()) {
                    return Err(Error::input(
                        field(name),
                        format!("entry {k} is {}, not finite", obs[k]),
                    ));
                }
            }
            if !st.episode_return.is_finite() {
                return Err(Error::input(
                    field("episode_return"),
                    format!("{} is not finite", st.episode_return),
                ));
            }
            for (name, a) in [("action", st.action), ("engine_action", st.engine_action)] {
                if !(-1.0..=1.0).contains(&a) {
                    return Err(Error::input(field(name), format!("{a} is outside [-1, 1]")));
                }
            }
            if st.length as f64 > max_length {
                return Err(Error::input(
                    field("length"),
                    format!(
                        "{} steps, more than the {max_length} a time limit of {} s allows",
                        st.length, config.time_limit
                    ),
                ));
            }
            if st.history.len() > config.sensors.delay + 1 {
                return Err(Error::input(
                    field("history"),
                    format!(
                        "{} readings, a sensor delay of {} keeps at most {}",
                        st.history.len(),
                        config.sensors.delay,
                        config.sensors.delay + 1
                    ),
                ));
            }
            let readings = st.history.iter().chain([&st.sensors]);
            if readings.flat_map(|r| r.values()).any(|v| !v.is_finite()) {
                return Err(Error::input(field("sensors"), "holds a non-finite reading"));
            }
            // The accumulator checks its own (private) fields.
            let periods = max_length * config.action_repeat as f64;
            st.metrics
                .check(&config.lock, config.control_period, periods)
                .map_err(|e| match e {
                    Error::InvalidInput { field: f, reason } => Error::input(field(&f), reason),
                    other => other,
                })?;
        }
        // The plants' own states are checked by the batch's restore; their clocks are the
        // episodes'.
        let duration = max_length * config.action_repeat as f64 * config.control_period;
        for (i, st) in self.batch.states.iter().enumerate() {
            if !(0.0..=duration).contains(&st.t) {
                return Err(Error::input(
                    format!("snapshot.states[{i}].t"),
                    format!(
                        "{} s, outside the episode's [0, {duration}] s (time limit {} s)",
                        st.t, config.time_limit
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Parses JSON text.
    pub fn from_json(text: &str) -> Result<Self> {
        serde_json::from_str(text).map_err(|e| Error::Parse {
            what: "environment snapshot".into(),
            message: e.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::VecEnv;

    /// A snapshot of a stepped env with `edit` applied to its JSON; the restore's error.
    fn restore_edited(edit: impl Fn(&mut serde_json::Value)) -> String {
        let config = EnvConfig {
            time_limit: 0.2,
            ..Default::default()
        };
        let mut env = VecEnv::new(config, 2, 1, None).unwrap();
        env.reset(None, None).unwrap();
        for _ in 0..5 {
            env.step(&[0.3, -0.2]).unwrap();
        }
        let mut v: serde_json::Value = serde_json::from_str(&env.snapshot().to_json()).unwrap();
        let before = env.snapshot();
        edit(&mut v);
        let snap = EnvSnapshot::from_json(&v.to_string()).unwrap();
        let e = env.restore(&snap).unwrap_err().to_string();
        assert_eq!(env.snapshot(), before, "nothing changed: {e}");
        e
    }

    #[test]
    fn a_snapshot_with_an_absurd_plant_state_is_a_named_error() {
        for (name, value, needle) in [
            ("omega_e", 1e308, "snapshot.states[1].omega_e"),
            ("x_v", 0.5, "snapshot.states[1].x_v"),
            ("p_1", -1e9, "snapshot.states[1].p_1"),
            ("temp_body", -300.0, "snapshot.states[1].temp_body"),
            ("omega_c2", 2e4, "snapshot.states[1].omega_c2"),
            ("t", 1e6, "snapshot.states[1].t"),
        ] {
            let e = restore_edited(|v| v["batch"]["states"][1][name] = value.into());
            assert!(e.contains(needle), "{name}: {e}");
        }
    }

    #[test]
    fn a_snapshot_with_an_impossible_episode_state_is_a_named_error() {
        let e = restore_edited(|v| v["slots"][1]["state"]["length"] = u64::MAX.into());
        assert!(
            e.contains("snapshot.env[1].length") && e.contains("time limit"),
            "{e}"
        );
        let e = restore_edited(|v| v["slots"][0]["state"]["action"] = 7.0.into());
        assert!(
            e.contains("snapshot.env[0].action") && e.contains("[-1, 1]"),
            "{e}"
        );
        let e = restore_edited(|v| v["slots"][0]["state"]["metrics"]["period"] = 0.0.into());
        assert!(
            e.contains("metrics.period") && e.contains("control period"),
            "{e}"
        );
        let e = restore_edited(|v| {
            v["slots"][1]["state"]["metrics"]["jerk_count"] = 1_000_000_000u64.into()
        });
        assert!(e.contains("snapshot.env[1].metrics.jerk_count"), "{e}");
        let e = restore_edited(|v| v["slots"][0]["state"]["metrics"]["t"] = 1e300.into());
        assert!(e.contains("snapshot.env[0].metrics.t"), "{e}");
        let e = restore_edited(|v| {
            v["slots"][0]["state"]["obs"].as_array_mut().unwrap().pop();
        });
        assert!(
            e.contains("snapshot.env[0].obs") && e.contains("entries"),
            "{e}"
        );
    }
}
