//! A lane group steps each of its envs bit for bit as the env steps alone (`PlantModel::step`),
//! also when its lanes settle at different periods (some held, some stepped in one period:
//! the group steps every lane and puts the settled ones back), with a different plant in
//! each lane. `bit_identity.rs` checks the same through the vector env, across thread counts
//! and batch sizes.

use env_core::params::Task;
use env_core::rng::env_rng;
use env_core::{Batch, ChainStep, Params, PlantModel, PlantState, Randomization};

fn bits(s: &PlantState) -> Vec<u64> {
    let mut v = Vec::new();
    s.write(|_, x| v.push(x.to_bits()));
    v
}

fn check(params: Vec<Params>, currents: &[f64], periods: usize) -> usize {
    let n = params.len();
    let mut batch = Batch::new(params.clone(), 1e-3, 1).expect("valid parameters");
    let alone: Vec<PlantModel> = params
        .into_iter()
        .map(|p| PlantModel::new(p, 1e-3).expect("valid parameters"))
        .collect();
    let mut states: Vec<PlantState> = alone.iter().map(|m| m.initial_state()).collect();
    let mut mixed = 0;
    for k in 0..periods {
        batch.step(currents).expect("finite currents");
        let chains: Vec<ChainStep> = (0..n)
            .map(|j| alone[j].step(&mut states[j], currents[j]))
            .collect();
        if chains.contains(&ChainStep::Held) && chains.contains(&ChainStep::Stepped) {
            mixed += 1;
        }
        for (j, s) in states.iter().enumerate() {
            assert!(
                bits(&batch.state(j)) == bits(s),
                "env {j} of the group differs from the env alone after period {k}"
            );
        }
    }
    mixed
}

#[test]
fn lanes_that_settle_apart_step_as_alone() {
    // Four currents: the clutch closes under 0.5 A and 0 A, stays open under 1.5 A, and
    // hovers under 0.75 A; each lane settles at its own period.
    let mixed = check(vec![Params::default(); 4], &[0.5, 0.0, 1.5, 0.75], 2000);
    assert!(
        mixed >= 100,
        "only {mixed} periods had held and stepped lanes together"
    );
}

#[test]
fn randomised_map_engine_plants_in_lanes_step_as_alone() {
    // Upshift plants (map engine, TCU) drawn from the task's randomisation: every lane its
    // own parameters; two groups and a remainder of one.
    let randomization = Randomization::for_task(Task::Upshift);
    let base = Params::for_task(Task::Upshift);
    let mut rng = env_rng(11, 0);
    let params = (0..9)
        .map(|_| randomization.sample(&base, &mut rng).expect("valid draw"))
        .collect();
    let currents: Vec<f64> = (0..9).map(|j| 0.1 + 0.15 * j as f64).collect();
    check(params, &currents, 1500);
}
