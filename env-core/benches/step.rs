//! Throughput of `Batch::step`: env-steps per second, one element = one env advanced one
//! 1 ms control period (40 sub-steps at the default 25 µs), for N envs on 1 and 2 threads.
//!
//! Run: `cargo bench -p env-core --bench step` (filter e.g. `-- batch/threads2`). Results and
//! the target are in BENCHMARKS.md.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use env_core::{Batch, Params};
use std::hint::black_box;
use std::time::{Duration, Instant};

const SIZES: [usize; 6] = [1, 16, 64, 256, 1024, 4096];
const THREADS: [usize; 2] = [1, 2];
const PERIOD: f64 = 1e-3;
/// 0.5 A puts the spool on its dump side: from the default (open) start the chamber drains,
/// the bearing returns over the Belleville peak, the plate clamps and the speeds lock, so an
/// episode visits every regime of the chain.
const CURRENT: f64 = 0.5;
/// Periods per episode before every env is reset (outside the timed region). Episodes are
/// short in use (engagement + settle window ≈ 1 s); without resets the hydraulic states of a
/// closed clutch decay into subnormal floats after ≈ 10-20 s simulated, and a step then costs
/// roughly 20× more, which would measure that pathology instead of the stepping (see
/// BENCHMARKS.md).
const EPISODE: u64 = 1000;

fn batch_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("batch");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    for threads in THREADS {
        for n in SIZES {
            let mut batch = Batch::new(vec![Params::default(); n], PERIOD, threads).unwrap();
            let currents = vec![CURRENT; n];
            let mut in_episode = 0u64;
            group.throughput(Throughput::Elements(n as u64));
            group.bench_function(BenchmarkId::new(format!("threads{threads}"), n), |b| {
                b.iter_custom(|iters| {
                    let mut elapsed = Duration::ZERO;
                    let mut left = iters;
                    while left > 0 {
                        if in_episode == EPISODE {
                            for i in 0..n {
                                batch.reset(i);
                            }
                            in_episode = 0;
                        }
                        let k = left.min(EPISODE - in_episode);
                        let start = Instant::now();
                        for _ in 0..k {
                            batch.step(black_box(&currents)).unwrap();
                        }
                        elapsed += start.elapsed();
                        in_episode += k;
                        left -= k;
                    }
                    elapsed
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, batch_step);
criterion_main!(benches);
