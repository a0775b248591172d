//! The stepping workload of the `step` bench, also counted by `baselines/examples/count_steps.rs`
//! (`spread` mode, which includes this file by path): N default plants under one constant
//! current, each at its own phase of an episode of [`EPISODE`] periods and reset when its
//! episode ends, as a vector env's autoreset does. Every step then costs about the episode's
//! average, whatever N or where a measurement starts: with all envs in the same phase, a
//! sample's cost depended on the part of the episode it fell on (the chain is held in the last
//! ≈ 26 % of it). Neighbouring envs are far apart in phase ([`PHASE_STRIDE`]), as in a vector
//! env whose episodes have drifted apart.

use env_core::{Batch, Params, PlantModel, PlantState};
use std::hint::black_box;

/// Control period \[s\].
pub const PERIOD: f64 = 1e-3;
/// 0.5 A puts the spool on its dump side: from the default (open) start the chamber drains,
/// the bearing returns over the Belleville peak, the plate clamps and the speeds lock, so an
/// episode visits every regime of the chain.
pub const CURRENT: f64 = 0.5;
/// Periods per episode. Episodes are short in use (engagement + settle window ≈ 1 s); without
/// resets the hydraulic states of a closed clutch decay into subnormal floats after ≈ 10-20 s
/// simulated, and a step then costs roughly 20× more, which would measure that pathology
/// instead of the stepping (see BENCHMARKS.md).
pub const EPISODE: usize = 1000;
/// Phase stride between neighbouring envs, prime to [`EPISODE`]: env `i` starts at phase
/// `617·i mod 1000`, and the first 1000 envs take every phase once.
pub const PHASE_STRIDE: usize = 617;

/// One episode's states: every env has the default plant and the same current, so an env at
/// phase `p` of its episode is in state `states[p]`.
pub fn episode_states() -> Vec<PlantState> {
    let model = PlantModel::new(Params::default(), PERIOD).expect("default parameters");
    let mut s = model.initial_state();
    (0..EPISODE)
        .map(|_| {
            let at = s;
            model.step(&mut s, CURRENT);
            at
        })
        .collect()
}

/// `n` envs at spread phases, stepped one period at a time.
pub struct Spread {
    batch: Batch,
    currents: Vec<f64>,
    /// For each step `t` (modulo [`EPISODE`]), the envs whose episode ends before it.
    resets: Vec<Vec<usize>>,
    t: usize,
}

impl Spread {
    /// `n` envs on `threads` threads, env `i` in `states[617·i mod 1000]`.
    pub fn new(n: usize, threads: usize, states: &[PlantState]) -> Self {
        let mut batch =
            Batch::new(vec![Params::default(); n], PERIOD, threads).expect("default parameters");
        let mut resets = vec![Vec::new(); EPISODE];
        for i in 0..n {
            let phase = i * PHASE_STRIDE % EPISODE;
            batch.set_state(i, &states[phase]);
            resets[(EPISODE - phase) % EPISODE].push(i);
        }
        Self {
            batch,
            currents: vec![CURRENT; n],
            resets,
            t: 0,
        }
    }

    /// Resets the envs whose episode ended, then steps every env one period.
    pub fn step(&mut self) {
        for &i in &self.resets[self.t] {
            self.batch.reset(i);
        }
        self.batch
            .step(black_box(&self.currents))
            .expect("finite currents");
        self.t = (self.t + 1) % EPISODE;
    }

    /// The batch, for a result to print (so that the stepping is not optimised away).
    #[allow(dead_code)] // `count_steps` prints from it; the bench's timing needs no result
    pub fn batch(&self) -> &Batch {
        &self.batch
    }
}
