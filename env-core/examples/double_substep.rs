//! Could the actuation chain take a doubled sub-step `2h` wherever nothing switches? An upper
//! bound on what event-refined stepping could keep of the accuracy (BENCHMARKS.md, issue 15,
//! ninth part).
//!
//! Run: `cargo run --release -p env-core --example double_substep`
//!
//! Steps the Fig. 6 profile from a closed clutch (the convergence test's run) four ways: at the
//! default sub-steps `h`, `H` (reference of the "vs h" column), at `h/16` (the convergence
//! test's finest run), at `2h`, `2H` throughout, and at `2h`, `2H` with every period whose end
//! state is in another discrete mode than its start (spool port open or closed, bearing at
//! rest or at a stop, plate at rest or clamped, clutch locked) stepped again from its start at
//! `h`, `H`: a refinement told of every event by an oracle, at no cost. Prints each signal's
//! worst deviation in % of its range in the `h/16` run, where the convergence test's bound
//! for "h vs h/2" is 0.1 %.

use env_core::params::InitialActuator;
use env_core::profile::{open_loop_periods, CurrentProfile};
use env_core::{Params, PlantModel, PlantState};

const SIGNALS: &[&str] = &[
    "x_v", "v_v", "q_1", "p_1", "q_2", "p_2", "x_c1", "v_c1", "f_b", "x_c2", "v_c2", "n_c", "T_c",
    "omega_c2", "theta_cg",
];
const PERIOD: f64 = 1e-3;

/// The discrete modes of a state, as bits: which spool port is open, whether the bearing is at
/// rest, moving out, at either stop, whether the plate rests or clamps, whether the clutch is
/// locked.
fn modes(s: &PlantState, p: &Params) -> u32 {
    [
        s.x_v > p.valve.fill_overlap,
        s.x_v < p.valve.dump_overlap,
        s.v_c1 == 0.0,
        s.v_c1 > 0.0,
        s.x_c1 <= 0.0,
        s.x_c1 >= p.actuator.bearing_travel,
        s.v_c2 == 0.0,
        s.n_c > 0.0,
        s.omega_e == s.omega_c2,
    ]
    .iter()
    .enumerate()
    .fold(0, |bits, (k, &on)| bits | (u32::from(on) << k))
}

fn model(substep_divisor: f64) -> PlantModel {
    let mut p = Params::default();
    p.numerics.max_substep /= substep_divisor;
    p.numerics.max_driveline_substep /= substep_divisor;
    p.scenario.initial_actuator = InitialActuator::Closed;
    PlantModel::new(p, PERIOD).expect("valid parameters")
}

/// Records the signals of `s` into `out[signal]`.
fn record(s: &PlantState, out: &mut [Vec<f64>]) {
    let mut values = vec![0.0; PlantState::LEN];
    s.write(|k, v| values[k] = v);
    for (col, name) in out.iter_mut().zip(SIGNALS) {
        col.push(values[PlantState::index_of(name).expect("a state variable")]);
    }
}

/// Worst `|a − b|` over the run in % of `reference`'s range, and its period.
fn worst(a: &[f64], b: &[f64], reference: &[f64]) -> (f64, usize) {
    let (lo, hi) = reference
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    a.iter()
        .zip(b)
        .map(|(x, y)| 100.0 * (x - y).abs() / (hi - lo))
        .enumerate()
        .fold((0.0, 0), |m, (k, e)| if e > m.0 { (e, k) } else { m })
}

fn main() {
    let (base, fine, double) = (model(1.0), model(16.0), model(0.5));
    let params = base.params().clone();
    let profile = CurrentProfile::builtin("fig6").expect("a built-in profile");
    let periods = open_loop_periods(PERIOD, profile.duration()).expect("a bounded run");
    let empty = || vec![Vec::with_capacity(periods as usize + 1); SIGNALS.len()];
    let (mut at_h, mut at_fine, mut at_2h, mut refined) = (empty(), empty(), empty(), empty());
    let mut s = [base.initial_state(); 4];
    for (state, out) in s
        .iter()
        .zip([&mut at_h, &mut at_fine, &mut at_2h, &mut refined])
    {
        record(state, out);
    }
    let mut redone = 0;
    for k in 0..periods {
        // The current of each period at its midpoint, as `run_open_loop` (the convergence test).
        let i_c = profile.eval((k as f64 + 0.5) * PERIOD);
        base.step(&mut s[0], i_c);
        fine.step(&mut s[1], i_c);
        double.step(&mut s[2], i_c);
        let start = s[3];
        double.step(&mut s[3], i_c);
        if modes(&s[3], &params) != modes(&start, &params) {
            s[3] = start;
            base.step(&mut s[3], i_c);
            redone += 1;
        }
        for (state, out) in s
            .iter()
            .zip([&mut at_h, &mut at_fine, &mut at_2h, &mut refined])
        {
            record(state, out);
        }
    }
    println!(
        "Fig. 6, {periods} periods; 2h refined: {redone} periods redone at h. Worst deviation in % \
         of the h/16 range (period):"
    );
    println!(
        "{:>9} | {:>16} | {:>16} | {:>16} | {:>16}",
        "signal", "2h vs h", "2h vs h/16", "refined vs h", "refined vs h/16"
    );
    for (k, name) in SIGNALS.iter().enumerate() {
        let cell = |(e, at): (f64, usize)| format!("{e:.4} % ({at:>4})");
        println!(
            "{name:>9} | {:>16} | {:>16} | {:>16} | {:>16}",
            cell(worst(&at_2h[k], &at_h[k], &at_fine[k])),
            cell(worst(&at_2h[k], &at_fine[k], &at_fine[k])),
            cell(worst(&refined[k], &at_h[k], &at_fine[k])),
            cell(worst(&refined[k], &at_fine[k], &at_fine[k])),
        );
    }
}
