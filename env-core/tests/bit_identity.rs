//! Trajectories do not depend on how the envs are laid out: env `i` of a vector steps bit for
//! bit the same whatever the thread count (1 or 2), the vector's size (1, 7, 64, 256: less
//! than one chunk, a remainder, several chunks of 16 or of 64 envs, `env_core::batch::chunk_len`)
//! and the env's position in it,
//! as long as it draws from the same `(seed, stream index)`. Checked on observations,
//! rewards, flags, episode summaries and the full plant state (`Batch::state`, every value
//! of `PlantState` by `f64::to_bits`), with randomisation and sensor noise on, a varying
//! action and short episodes (so that autoresets with fresh draws happen inside the run),
//! for the default task (held engine) and for `upshift` (map engine and TCU).
//!
//! The vector steps its plants in groups of four lanes (`env_core::lanes`), the rest one by
//! one: N = 1 steps alone, N = 7 one group and a remainder of three, N = 33 eight groups and
//! one, N = 64 sixteen groups, N = 256 sixty-four in four chunks; the stream offsets put an
//! env in another lane or in the remainder. `tests/lanes.rs` checks a group whose lanes settle at different periods.

use env_core::params::Task;
use env_core::spec::ObservationSet;
use env_core::{EnvConfig, Randomization, VecEnv};

/// Steps per run: a few episodes of each task's short time limit.
const STEPS: usize = 300;
const SEED: u64 = 21;

/// The action of the env with stream index `stream` at step `k`: varies in time and across
/// envs, covers the whole range, and depends only on `(stream, k)`.
fn action(stream: u64, k: usize) -> f32 {
    let phase = 0.37 * k as f64 + 1.3 * stream as f64;
    (phase.sin() * 1.2).clamp(-1.0, 1.0) as f32
}

fn engagement() -> EnvConfig {
    EnvConfig {
        randomization: Randomization::nominal(),
        sensors: env_core::env::SensorModel {
            position_noise: 5e-6,
            pressure_noise: 2e3,
            speed_noise: 0.5,
            current_noise: 1e-3,
            delay: 2,
            ..Default::default()
        },
        // ≈ 2.5 episodes in `STEPS`.
        time_limit: 0.12,
        ..Default::default()
    }
}

fn upshift() -> EnvConfig {
    EnvConfig {
        randomization: Randomization::for_task(Task::Upshift),
        observation: ObservationSet::Full,
        time_limit: 0.1,
        ..EnvConfig::for_task(Task::Upshift)
    }
}

/// Everything env `j` of `env` produced in its last step, as bits.
fn record(env: &VecEnv, j: usize) -> Vec<u64> {
    let out = env.outputs();
    let d = out.obs_dim;
    let mut v: Vec<u64> = out.observations[j * d..(j + 1) * d]
        .iter()
        .chain(&out.final_observations[j * d..(j + 1) * d])
        .map(|x| u64::from(x.to_bits()))
        .collect();
    v.push(out.rewards[j].to_bits());
    v.push(out.jerk[j].to_bits());
    v.push(u64::from(out.terminated[j]));
    v.push(u64::from(out.truncated[j]));
    v.push(u64::from(out.reset_in_step[j]));
    // Debug prints every float in its shortest round-trip form: equal text, equal bits.
    v.extend(format!("{:?}", out.summaries[j]).bytes().map(u64::from));
    env.batch().state(j).write(|_, x| v.push(x.to_bits()));
    v
}

/// `trace[k][j]`: the record of env `j < 64` after step `k` (`k = 0` is the reset) of a vector
/// of `n` envs with streams `offset..offset + n`, stepped with `threads` threads; and the number
/// of episodes that ended.
fn run(config: &EnvConfig, threads: usize, n: usize, offset: u64) -> (Vec<Vec<Vec<u64>>>, usize) {
    let config = EnvConfig {
        threads,
        ..config.clone()
    };
    let mut env = VecEnv::new_at(config, n, SEED, offset, None).expect("valid config");
    let all = |env: &VecEnv| (0..n.min(64)).map(|j| record(env, j)).collect::<Vec<_>>();
    let mut trace = vec![all(&env)];
    let mut episodes = 0;
    for k in 0..STEPS {
        let actions: Vec<f32> = (0..n as u64).map(|j| action(offset + j, k)).collect();
        env.step(&actions).expect("finite actions");
        trace.push(all(&env));
        episodes += env.outputs().summaries.iter().flatten().count();
    }
    (trace, episodes)
}

fn check(name: &str, config: EnvConfig) {
    // Chunks of 64 envs (`chunk_len(256, 1)`); the others have chunks of 16.
    let (reference, episodes) = run(&config, 1, 256, 0);
    // The runs must exercise the episode logic (autoreset with fresh draws), not only the
    // plant: two episodes per env on average.
    assert!(
        episodes >= 2 * 256,
        "{name}: only {episodes} episodes ended in {STEPS} steps"
    );
    for (threads, n, offset) in [
        (1, 64, 0),
        (2, 64, 0),
        (1, 1, 0),
        (2, 1, 0),
        (1, 7, 0),
        (2, 7, 0),
        (1, 7, 40),
        (2, 7, 57),
        (2, 33, 20),
    ] {
        let (trace, _) = run(&config, threads, n, offset);
        for (k, (got, want)) in trace.iter().zip(&reference).enumerate() {
            for (j, record) in got.iter().enumerate() {
                let stream = offset as usize + j;
                assert!(
                    *record == want[stream],
                    "{name}: env {j} of {n} (stream {stream}, {threads} threads) differs from \
                     stream {stream} of the 1-thread 256-env run after step {k}"
                );
            }
        }
    }
}

#[test]
fn engagement_is_bit_identical_across_threads_sizes_and_positions() {
    check("engagement", engagement());
}

#[test]
fn upshift_is_bit_identical_across_threads_sizes_and_positions() {
    check("upshift", upshift());
}

#[test]
fn the_check_sees_a_different_stream() {
    // The comparison can fail: the same env at a neighbouring stream index differs.
    let config = engagement();
    let (a, _) = run(&config, 1, 2, 0);
    let (b, _) = run(&config, 1, 1, 1);
    assert!(a.iter().zip(&b).any(|(a, b)| a[0] != b[0]));
    assert_eq!(
        a.iter().map(|r| &r[1]).collect::<Vec<_>>(),
        b.iter().map(|r| &r[0]).collect::<Vec<_>>()
    );
}
