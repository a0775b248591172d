//! The environment rules of `VecEnv`, tested in the core itself (direct mode: no baseline
//! needed): seeded and masked resets with stream offsets, the step-outputs view, the three
//! autoreset modes, validation and snapshots.

use env_core::{AutoReset, EnvConfig, EnvSnapshot, Error, Randomization, Seeds, VecEnv};

fn config(autoreset: AutoReset) -> EnvConfig {
    EnvConfig {
        randomization: Randomization::nominal(),
        // Short episodes: every mode's end-of-episode path runs within a few steps.
        time_limit: 0.005,
        autoreset,
        threads: 1,
        ..Default::default()
    }
}

fn env(autoreset: AutoReset, n: usize, seed: u64) -> VecEnv {
    VecEnv::new(config(autoreset), n, seed, None).unwrap()
}

fn row(env: &VecEnv, i: usize) -> Vec<f32> {
    let d = env.obs_dim();
    env.observations()[i * d..(i + 1) * d].to_vec()
}

#[test]
fn env_k_of_a_vector_equals_a_shard_starting_at_k() {
    let mut whole = env(AutoReset::NextStep, 5, 3);
    let mut shard = VecEnv::new_at(config(AutoReset::NextStep), 2, 3, 3, None).unwrap();
    for i in 0..2 {
        assert_eq!(row(&whole, 3 + i), row(&shard, i));
    }
    // Reseeded through the offset as well.
    whole.reset(Some(9), None).unwrap();
    shard.reset_with(Seeds::All(9), None, 3).unwrap();
    for i in 0..2 {
        assert_eq!(row(&whole, 3 + i), row(&shard, i));
    }
}

#[test]
fn per_env_seeds_keep_the_streams_of_unseeded_envs() {
    let mut a = env(AutoReset::NextStep, 3, 0);
    let mut b = env(AutoReset::NextStep, 3, 0);
    a.reset_with(Seeds::Each(&[Some(5), None, Some(7)]), None, 0)
        .unwrap();
    // Env 1 went on with its own stream: what a plain reset of b's env 1 draws.
    b.reset(None, None).unwrap();
    assert_eq!(row(&a, 1), row(&b, 1));
    let mut c = env(AutoReset::NextStep, 3, 0);
    c.reset(Some(5), None).unwrap();
    assert_eq!(row(&a, 0), row(&c, 0));
    assert_ne!(row(&a, 2), row(&c, 2));
}

#[test]
fn bad_resets_are_refused_before_any_change() {
    let mut e = env(AutoReset::NextStep, 3, 0);
    let before = e.snapshot();
    let err = e.reset_with(Seeds::Each(&[Some(1)]), None, 0).unwrap_err();
    assert!(matches!(err, Error::InvalidInput { ref field, .. } if field == "seed"));
    let err = e.reset(Some(1), Some(&[true])).unwrap_err();
    assert!(matches!(err, Error::InvalidInput { ref field, .. } if field == "reset_mask"));
    assert_eq!(e.snapshot(), before);
}

#[test]
fn masked_reset_leaves_the_other_envs_alone() {
    let mut e = env(AutoReset::NextStep, 2, 0);
    e.step(&[0.0, 0.0]).unwrap();
    let kept = row(&e, 1);
    e.reset(Some(4), Some(&[true, false])).unwrap();
    assert_eq!(row(&e, 1), kept);
    assert_eq!(e.observations()[0], 0.0, "env 0 restarted at t = 0");
}

/// Steps all envs with action -1 until every env has ended an episode once.
fn run_to_end(e: &mut VecEnv) -> usize {
    let n = e.num_envs();
    for k in 1..=10 {
        e.step(&vec![-1.0; n]).unwrap();
        if e.outputs().any_done() {
            return k;
        }
    }
    panic!("no episode ended");
}

#[test]
fn next_step_autoreset_reports_the_reset_envs() {
    let mut e = env(AutoReset::NextStep, 2, 0);
    run_to_end(&mut e);
    let out = e.outputs();
    assert!(out.truncated.iter().all(|&t| t));
    assert!(out.summaries.iter().all(Option::is_some));
    assert!(out.reset_in_step.iter().all(|&r| !r));
    let final_obs = out.final_observations.to_vec();
    assert_eq!(final_obs, e.observations());
    // The next step resets instead of stepping: reward 0, first observation, flagged.
    e.step(&[1.0, 1.0]).unwrap();
    let out = e.outputs();
    assert!(out.reset_in_step.iter().all(|&r| r));
    assert!(out.rewards.iter().all(|&r| r == 0.0));
    assert!(out.summaries.iter().all(Option::is_none));
    assert_eq!(e.observations()[0], 0.0);
    assert!(
        !out.holds_every_row(out.jerk),
        "the reset rows have no step"
    );
    e.step(&[1.0, 1.0]).unwrap();
    let out = e.outputs();
    assert!(out.reset_in_step.iter().all(|&r| !r));
    assert!(out.holds_every_row(out.jerk));
    let mut with_none = out.jerk.to_vec();
    with_none[1] = f64::NAN;
    assert!(!out.holds_every_row(&with_none), "NaN stands for none");
}

#[test]
fn same_step_autoreset_keeps_the_outputs_of_the_ending_step() {
    let mut e = env(AutoReset::SameStep, 2, 0);
    run_to_end(&mut e);
    let out = e.outputs();
    assert!(out.truncated.iter().all(|&t| t));
    // The reward is the cost spread over the episode: a time-out is a failure, charged on
    // its last step (was the old reward's timeout_penalty). The step's own cost increment
    // can be slightly negative (the RMS jerk falls), hence the margin.
    let penalty = env_core::env::RewardWeights::default().failure;
    assert!(
        out.rewards.iter().all(|&r| r <= -0.9 * penalty),
        "timeout charged"
    );
    assert_eq!(e.observations()[0], 0.0, "already reset");
    assert!(out.final_observations[0] > 0.0, "final obs at the limit");
    assert!(out.reset_in_step.iter().all(|&r| !r));
}

#[test]
fn disabled_autoreset_refuses_to_step_a_finished_env() {
    let mut e = env(AutoReset::Disabled, 2, 0);
    run_to_end(&mut e);
    let err = e.step(&[0.0, 0.0]).unwrap_err();
    assert!(err.to_string().contains("reset it"), "{err}");
    e.reset(None, Some(&[true, true])).unwrap();
    e.step(&[0.0, 0.0]).unwrap();
}

#[test]
fn snapshots_resume_bit_for_bit_and_refuse_other_configs() {
    let mut a = env(AutoReset::NextStep, 3, 11);
    for k in 0..4 {
        a.step(&[k as f32 * 0.1, -0.5, 0.9]).unwrap();
    }
    let snap = a.snapshot();
    let mut b = env(AutoReset::NextStep, 3, 99);
    b.restore(&EnvSnapshot::from_json(&snap.to_json()).unwrap())
        .unwrap();
    for k in 0..8 {
        let act = [0.3, k as f32 * -0.1, 0.0];
        a.step(&act).unwrap();
        b.step(&act).unwrap();
        assert_eq!(a.observations(), b.observations());
        assert_eq!(a.outputs().rewards, b.outputs().rewards);
        assert_eq!(a.outputs().reset_in_step, b.outputs().reset_in_step);
    }
    let mut other = VecEnv::new(config(AutoReset::SameStep), 3, 0, None).unwrap();
    assert!(other.restore(&snap).is_err());
}

#[test]
fn construction_validates_and_bounds_sizes() {
    let err = VecEnv::new(EnvConfig::default(), 0, 0, None).unwrap_err();
    assert!(err.to_string().contains("num_envs"), "{err}");
    let threads = EnvConfig {
        threads: 5000,
        ..Default::default()
    };
    let err = VecEnv::new(threads, 1, 0, None).unwrap_err();
    assert!(err.to_string().contains("threads"), "{err}");
    let mut bad = EnvConfig::default();
    bad.params.valve.spool_mass = -1.0;
    let err = VecEnv::new(bad, 1, 0, None).unwrap_err();
    assert!(err.to_string().contains("params.valve.spool_mass"), "{err}");
    let residual = EnvConfig {
        action_mode: env_core::ActionMode::Residual,
        ..Default::default()
    };
    let err = VecEnv::new(residual, 1, 0, None).unwrap_err();
    assert!(err.to_string().contains("factory"), "{err}");
}

#[test]
fn action_spec_follows_the_mode() {
    let e = env(AutoReset::NextStep, 1, 0);
    let a = e.action_signals();
    assert_eq!(a.len(), 1);
    assert_eq!(
        (a[0].name.as_str(), a[0].low, a[0].high),
        ("i_c", -1.0, 1.0)
    );
}
