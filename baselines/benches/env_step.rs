//! Cost of the environment step with the backstepping baseline inside it (residual mode)
//! against the direct mode, at the same N and thread count.
//!
//! `cargo bench -p baselines --bench env_step`; one element = one env stepped one 1 ms period.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use env_core::{ActionMode, EnvConfig};
use std::time::Duration;

fn env_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("env_step");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    for &n in &[16usize, 1024] {
        for threads in [1usize, 2] {
            for mode in [ActionMode::Direct, ActionMode::Residual] {
                let cfg = EnvConfig {
                    action_mode: mode,
                    threads,
                    ..Default::default()
                };
                let mut env = baselines::make_env(cfg, n, 0).expect("valid config");
                let actions = vec![0.0f32; n];
                group.throughput(Throughput::Elements(n as u64));
                let id = BenchmarkId::new(format!("{mode:?}/threads={threads}"), n);
                group.bench_function(id, |b| {
                    b.iter(|| env.step(&actions).expect("valid actions"))
                });
            }
        }
    }
    group.finish();
}

criterion_group!(benches, env_step);
criterion_main!(benches);
