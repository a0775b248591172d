//! Throughput of `Batch::step`: env-steps per second, one element = one env advanced one
//! 1 ms control period (40 sub-steps at the default 25 µs), for N envs on 1 and 2 threads.
//!
//! Every env runs episodes of [`EPISODE`] periods under one constant current, each at its own
//! phase of the episode (env `i` starts at phase `617·i mod EPISODE`, and is reset when its
//! episode ends, inside the timed loop, as a vector env's autoreset does). So every timed step
//! costs about the episode's average, whatever N, the sample size or where the measurement
//! starts: with all envs in the same phase, a sample's cost depended on the part of the episode
//! it fell on (the chain is held in the last ≈ 20 % of it), and the medians at N ≥ 1024, where
//! a measurement covers about one episode, were off by up to 2×. The phases of neighbouring
//! envs are far apart (617 is prime to 1000), as in a vector env whose episodes have drifted
//! apart: a lane group then rarely has all four envs settled (the conservative case; envs in
//! lock step would share the held periods).
//!
//! Run: `cargo bench -p env-core --bench step` (filter e.g. `-- batch/threads2`). Results and
//! the target are in BENCHMARKS.md.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use env_core::{Batch, Params, PlantModel, PlantState};
use std::hint::black_box;
use std::time::Duration;

const SIZES: [usize; 6] = [1, 16, 64, 256, 1024, 4096];
const THREADS: [usize; 2] = [1, 2];
const PERIOD: f64 = 1e-3;
/// 0.5 A puts the spool on its dump side: from the default (open) start the chamber drains,
/// the bearing returns over the Belleville peak, the plate clamps and the speeds lock, so an
/// episode visits every regime of the chain.
const CURRENT: f64 = 0.5;
/// Periods per episode. Episodes are short in use (engagement + settle window ≈ 1 s); without
/// resets the hydraulic states of a closed clutch decay into subnormal floats after ≈ 10-20 s
/// simulated, and a step then costs roughly 20× more, which would measure that pathology
/// instead of the stepping (see BENCHMARKS.md).
const EPISODE: usize = 1000;

/// One episode's states: every env has the default plant and the same current, so an env at
/// phase `p` of its episode is in state `states[p]`.
fn episode_states() -> Vec<PlantState> {
    let model = PlantModel::new(Params::default(), PERIOD).unwrap();
    let mut s = model.initial_state();
    (0..EPISODE)
        .map(|_| {
            let at = s;
            model.step(&mut s, CURRENT);
            at
        })
        .collect()
}

/// Phase stride between neighbouring envs, prime to [`EPISODE`]: the first 1000 envs take
/// every phase once.
const PHASE_STRIDE: usize = 617;

/// `n` envs spread over the episode's phases, and for each step `t` of the timed loop (modulo
/// `EPISODE`) the envs whose episode ends before it.
fn staggered_batch(n: usize, threads: usize, states: &[PlantState]) -> (Batch, Vec<Vec<usize>>) {
    let mut batch = Batch::new(vec![Params::default(); n], PERIOD, threads).unwrap();
    let mut resets = vec![Vec::new(); EPISODE];
    for i in 0..n {
        let phase = i * PHASE_STRIDE % EPISODE;
        batch.set_state(i, &states[phase]);
        resets[(EPISODE - phase) % EPISODE].push(i);
    }
    (batch, resets)
}

fn batch_step(c: &mut Criterion) {
    let states = episode_states();
    let mut group = c.benchmark_group("batch");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    for threads in THREADS {
        for n in SIZES {
            let (mut batch, resets) = staggered_batch(n, threads, &states);
            let currents = vec![CURRENT; n];
            let mut t = 0usize;
            group.throughput(Throughput::Elements(n as u64));
            group.bench_function(BenchmarkId::new(format!("threads{threads}"), n), |b| {
                b.iter(|| {
                    for &i in &resets[t] {
                        batch.reset(i);
                    }
                    batch.step(black_box(&currents)).unwrap();
                    t = (t + 1) % EPISODE;
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, batch_step);
criterion_main!(benches);
