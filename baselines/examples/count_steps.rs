//! Fixed, deterministic stepping work for instruction counting, so that two builds can be
//! compared on a loaded machine (BENCHMARKS.md, "Redesign of the environment rules"):
//!
//! ```sh
//! cargo build --release -p baselines --example count_steps
//! valgrind --tool=callgrind target/release/examples/count_steps residual 64 400
//! ```
//!
//! `count_steps MODE N STEPS`: `batch` (plant only, 0.5 A), `spread` (the `step` bench's
//! workload, `env-core/benches/spread/mod.rs`: the same, each env at its own phase of a
//! 1000-period episode and reset at its end), `direct` or `residual`
//! (`VecEnv::step` with the action −1/3, the paper's held-torque engine), or a task name
//! (`upshift`, `downshift`, `launch`: the task's preset with the map engine and the TCU, residual
//! mode, zero action); the difference of two step counts gives the instructions per env-step
//! without the construction.

#[path = "../../env-core/benches/spread/mod.rs"]
mod spread;

use env_core::params::Task;
use env_core::{ActionMode, Batch, EnvConfig, Params};
use std::hint::black_box;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: count_steps batch|spread|direct|residual|upshift|downshift|launch N STEPS";
    let (Some(mode), Some(n), Some(steps)) = (
        args.get(1),
        args.get(2).and_then(|a| a.parse::<usize>().ok()),
        args.get(3).and_then(|a| a.parse::<usize>().ok()),
    ) else {
        eprintln!("{usage}");
        std::process::exit(2);
    };
    match mode.as_str() {
        "batch" => {
            let mut b = Batch::new(vec![Params::default(); n], 1e-3, 1).expect("valid");
            let currents = vec![0.5; n];
            for _ in 0..steps {
                b.step(black_box(&currents)).expect("finite currents");
            }
            println!("{}", b.state(0).x_c1);
        }
        "spread" => {
            let states = spread::episode_states();
            let mut workload = spread::Spread::new(n, 1, &states);
            for _ in 0..steps {
                workload.step();
            }
            println!("{}", workload.batch().state(0).x_c1);
        }
        "direct" | "residual" => {
            let config = EnvConfig {
                action_mode: if mode == "residual" {
                    ActionMode::Residual
                } else {
                    ActionMode::Direct
                },
                threads: 1,
                ..Default::default()
            };
            let mut env = baselines::make_env(config, n, 1).expect("valid");
            let actions = vec![-1.0f32 / 3.0; n];
            for _ in 0..steps {
                env.step(black_box(&actions)).expect("finite actions");
            }
            println!("{}", env.observations()[1]);
        }
        task @ ("upshift" | "downshift" | "launch") => {
            let task: Task = env_core::names::parse_name("task", task).expect("a task name");
            let config = EnvConfig {
                action_mode: ActionMode::Residual,
                threads: 1,
                ..EnvConfig::for_task(task)
            };
            let mut env = baselines::make_env(config, n, 1).expect("valid");
            let actions = vec![0.0f32; n];
            for _ in 0..steps {
                env.step(black_box(&actions)).expect("finite actions");
            }
            println!("{}", env.observations()[1]);
        }
        _ => {
            eprintln!("{usage}");
            std::process::exit(2);
        }
    }
}
