//! Throughput of `Batch::step`: env-steps per second, one element = one env advanced one
//! 1 ms control period (40 sub-steps at the default 25 µs), for N envs on 1 and 2 threads.
//!
//! The workload is [`spread`]'s: every env at its own phase of a 1000-period episode under one
//! constant current, reset when its episode ends, inside the timed loop. So every timed step
//! costs about the episode's average, whatever N, the sample size or where the measurement
//! starts: with all envs in the same phase the medians at N ≥ 1024, where a measurement covers
//! about one episode, were off by up to 2×. Neighbouring envs are far apart in phase; the
//! batch puts the envs whose chain settled into lane groups of their own within each chunk
//! (`Chunk::step_plants`, `batch::chunk_len`).
//!
//! Run: `cargo bench -p env-core --bench step` (filter e.g. `-- batch/threads2`). Results and
//! the target are in BENCHMARKS.md.

mod spread;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use spread::Spread;
use std::time::Duration;

const SIZES: [usize; 6] = [1, 16, 64, 256, 1024, 4096];
const THREADS: [usize; 2] = [1, 2];

fn batch_step(c: &mut Criterion) {
    let states = spread::episode_states();
    let mut group = c.benchmark_group("batch");
    for threads in THREADS {
        for n in SIZES {
            let mut workload = Spread::new(n, threads, &states);
            group.throughput(Throughput::Elements(n as u64));
            group.bench_function(BenchmarkId::new(format!("threads{threads}"), n), |b| {
                b.iter(|| workload.step())
            });
        }
    }
    group.finish();
}

// The defaults in the config, not on the group: the command line's `--measurement-time` and
// `--warm-up-time` override a config but not a group's own settings.
criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    targets = batch_step
}
criterion_main!(benches);
