//! Prints an FNV-1a hash of every `f64::to_bits` of a few trajectories, to check that a change
//! to the stepping leaves the results bit for bit as they were (run it on both builds).
//!
//! Run: `cargo run --release -p env-core --example trajectory_hash`
//!
//! Covers the default engagement (held engine), `upshift` (map engine, TCU) and `launch`,
//! each 1.5 s under a varying current, and a batch of 37 randomised plants (several lane
//! groups and a remainder) under currents that differ per env.

use env_core::params::Task;
use env_core::rng::env_rng;
use env_core::{Batch, Params, Randomization};

fn fnv(hash: &mut u64, x: f64) {
    for b in x.to_bits().to_le_bytes() {
        *hash ^= u64::from(b);
        *hash = hash.wrapping_mul(0x100_0000_01b3);
    }
}

fn current(t: f64, j: usize) -> f64 {
    0.75 + 0.7 * (7.0 * t + 0.9 * j as f64).sin() + 0.1 * (53.0 * t).sin()
}

fn run(name: &str, params: Vec<Params>, periods: usize) {
    let n = params.len();
    let mut batch = Batch::new(params, 1e-3, 1).expect("valid parameters");
    let mut hash = 0xcbf2_9ce4_8422_2325u64;
    for k in 0..periods {
        let t = k as f64 * 1e-3;
        let currents: Vec<f64> = (0..n).map(|j| current(t, j)).collect();
        batch.step(&currents).expect("finite currents");
        for j in 0..n {
            batch.state(j).write(|_, x| fnv(&mut hash, x));
        }
    }
    println!("{name:<12} {hash:016x}");
}

fn main() {
    for task in [Task::Engagement, Task::Upshift, Task::Launch] {
        run(&format!("{task:?}"), vec![Params::for_task(task)], 1500);
    }
    let mut rng = env_rng(5, 0);
    let randomization = Randomization::for_task(Task::Upshift);
    let params = (0..37)
        .map(|_| randomization.sample(&Params::for_task(Task::Upshift), &mut rng))
        .collect::<Result<Vec<_>, _>>()
        .expect("valid draws");
    run("randomised", params, 600);
}
