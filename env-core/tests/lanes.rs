//! A lane group steps each of its envs bit for bit as the env steps alone (`PlantModel::step`),
//! also when its lanes settle at different periods (some held, some stepped in one period:
//! the group steps every lane and puts the settled ones back), with a different plant in
//! each lane, and when the batch regroups its envs by their last period (the held ones
//! together), and when the envs of a batch have different driveline sub-steps (they cannot
//! share a group) or different line mode counts (they can). `bit_identity.rs` checks the same
//! through the vector env, across thread counts and batch sizes.

use env_core::params::Task;
use env_core::rng::env_rng;
use env_core::{Batch, ChainStep, Params, PlantModel, PlantState, Randomization};

fn bits(s: &PlantState) -> Vec<u64> {
    let mut v = Vec::new();
    s.write(|_, x| v.push(x.to_bits()));
    v
}

/// Steps `params` in one batch and each alone under `currents` for `periods`, checks every
/// state's bits after every period, and returns each period's outcomes (of the envs alone).
fn check(params: Vec<Params>, currents: &[f64], periods: usize) -> Vec<Vec<ChainStep>> {
    check_from(params, |_| {}, currents, periods).0
}

/// [`check`] from the initial states changed by `start`; also returns the final states.
fn check_from(
    params: Vec<Params>,
    start: impl Fn(&mut PlantState),
    currents: &[f64],
    periods: usize,
) -> (Vec<Vec<ChainStep>>, Vec<PlantState>) {
    let n = params.len();
    let mut batch = Batch::new(params.clone(), 1e-3, 1).expect("valid parameters");
    let alone: Vec<PlantModel> = params
        .into_iter()
        .map(|p| PlantModel::new(p, 1e-3).expect("valid parameters"))
        .collect();
    let mut states: Vec<PlantState> = alone.iter().map(|m| m.initial_state()).collect();
    for (j, s) in states.iter_mut().enumerate() {
        start(s);
        batch.set_state(j, s);
    }
    let mut outcomes = Vec::with_capacity(periods);
    for k in 0..periods {
        batch.step(currents).expect("finite currents");
        let chains: Vec<ChainStep> = (0..n)
            .map(|j| alone[j].step(&mut states[j], currents[j]))
            .collect();
        for (j, s) in states.iter().enumerate() {
            assert!(
                bits(&batch.state(j)) == bits(s),
                "env {j} of the group differs from the env alone after period {k}"
            );
        }
        outcomes.push(chains);
    }
    (outcomes, states)
}

/// Periods in which some envs were held and others stepped.
fn mixed(outcomes: &[Vec<ChainStep>]) -> usize {
    outcomes
        .iter()
        .filter(|c| c.contains(&ChainStep::Held) && c.contains(&ChainStep::Stepped))
        .count()
}

#[test]
fn lanes_that_settle_apart_step_as_alone() {
    // Four currents: the clutch closes under 0.5 A and 0 A, stays open under 1.5 A, and
    // hovers under 0.75 A; each lane settles at its own period.
    let mixed = mixed(&check(
        vec![Params::default(); 4],
        &[0.5, 0.0, 1.5, 0.75],
        2000,
    ));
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

#[test]
fn envs_regrouped_by_their_last_period_step_as_alone() {
    // One chunk of 16 envs, the four currents above in turn: the envs held in a period are
    // spread over the four index-aligned groups, so the batch regroups them (the held ones
    // first) and their groups' memberships change from period to period.
    let currents: Vec<f64> = (0..16).map(|j| [0.5, 0.0, 1.5, 0.75][j % 4]).collect();
    let outcomes = check(vec![Params::default(); 16], &currents, 2000);
    // Periods after one in which at least four envs were held, none of the aligned fours
    // entirely: only a regrouped lane group can hold its chain there.
    let regrouped = outcomes
        .windows(2)
        .filter(|w| {
            let held: Vec<bool> = w[0].iter().map(|&c| c == ChainStep::Held).collect();
            let aligned = held.chunks(4).any(|g| g.iter().all(|&h| h));
            held.iter().filter(|&&h| h).count() >= 4 && !aligned
        })
        .count();
    assert!(
        regrouped >= 100,
        "only {regrouped} periods needed a regrouped lane group"
    );
}

#[test]
fn envs_with_different_driveline_substeps_step_as_alone() {
    // k = 1, 2, 4, 5 chain sub-steps per driveline sub-step, twice each and interleaved: the
    // lane groups may only join envs of the same k.
    let params: Vec<Params> = [2.5e-5, 5e-5, 1e-4, 1.25e-4, 1e-4, 5e-5, 2.5e-5, 1.25e-4]
        .iter()
        .map(|&h| {
            let mut p = Params::default();
            p.numerics.max_driveline_substep = h;
            p
        })
        .collect();
    let ks: Vec<f64> = params
        .iter()
        .map(|p| {
            PlantModel::new(p.clone(), 1e-3)
                .unwrap()
                .driveline_substep()
                / 2.5e-5
        })
        .collect();
    assert_eq!(
        ks.iter().map(|k| k.round() as usize).collect::<Vec<_>>(),
        [1, 2, 4, 5, 4, 2, 1, 5]
    );
    let currents: Vec<f64> = (0..8).map(|j| [0.5, 0.0, 1.5, 0.75][j % 4]).collect();
    check(params, &currents, 1500);
}

/// Default plants with these line mode counts.
fn with_line_modes(modes: &[usize]) -> Vec<Params> {
    modes
        .iter()
        .map(|&modes| {
            let mut p = Params::default();
            p.line.modes = modes;
            p
        })
        .collect()
}

#[test]
fn envs_with_different_line_mode_counts_share_a_group_and_step_as_alone() {
    // 1, 3, 6 and 8 modes in each four: a group steps the largest count, the others' extra
    // modes as exact zeros; one env alone steps all eight entries.
    let params = with_line_modes(&[1, 3, 6, 8, 8, 6, 3, 1]);
    let currents: Vec<f64> = (0..8).map(|j| [0.5, 0.0, 1.5, 0.75][j % 4]).collect();
    check(params, &currents, 1500);

    // A state that holds values in unused modes: both the group and the env alone start the
    // period from zeros there (groups of at most 6 modes never step entries 6 and 7).
    let params = with_line_modes(&[6, 6, 6, 6, 1, 3, 3, 1]);
    let unused = |s: &mut PlantState| {
        s.line.p[7] = 1e5;
        s.line.q[6] = -1e-6;
    };
    let (_, states) = check_from(params, unused, &currents, 50);
    assert_eq!(
        states[2].line.p[7], 0.0,
        "an unused mode is zero after a period"
    );
}
