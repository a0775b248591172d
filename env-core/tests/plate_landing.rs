//! Plate landing on the lining (docs/MODEL.md §6, "Lining contact damping"): in the Fig. 6
//! open-loop drive the plate lifts clear, comes back and, once it first touches the lining
//! again, never loses contact (no bounce: `n_c > 0` at every sub-step-resolved sample after
//! the first touch).

use env_core::params::InitialActuator;
use env_core::profile::{simulate_open_loop, CurrentProfile};
use env_core::Params;

/// Samples at 50 µs (two default sub-steps) so that a bounce of ≈ 2 ms cannot hide between
/// samples.
const PERIOD: f64 = 5e-5;

/// `(time of the first touch after the lift, time and lift of the first loss of contact after it)`.
fn landing(p: Params) -> (f64, Option<(f64, f64)>) {
    let kiss = p.plate.kiss_travel + p.plate.kiss_point_offset;
    let profile = CurrentProfile::builtin("fig6").unwrap();
    let states = simulate_open_loop(p, &profile, PERIOD, profile.duration()).unwrap();
    let lifted = states
        .iter()
        .position(|s| s.x_c2 > kiss)
        .expect("the plate never lifted");
    let touch = lifted
        + states[lifted..]
            .iter()
            .position(|s| s.x_c2 < kiss)
            .expect("the plate never came back");
    let lost = states[touch..]
        .iter()
        .find(|s| s.x_c2 >= kiss)
        .map(|s| (s.t, s.x_c2 - kiss));
    (states[touch].t, lost)
}

#[test]
fn plate_does_not_bounce_in_the_fig6_drive() {
    let mut p = Params::default();
    p.scenario.initial_actuator = InitialActuator::Closed;
    let (touch, lost) = landing(p);
    println!("first touch at {touch:.5} s, loss of contact after it: {lost:?}");
    assert!(
        lost.is_none(),
        "contact lost at {lost:?} after the first touch at {touch} s"
    );
}

/// Without the contact damping the plate bounces (the test above can fail).
#[test]
fn undamped_contact_bounces() {
    let mut p = Params::default();
    p.scenario.initial_actuator = InitialActuator::Closed;
    p.plate.contact_damping = 0.0;
    let (touch, lost) = landing(p);
    println!("undamped: first touch at {touch:.5} s, loss of contact after it: {lost:?}");
    assert!(lost.is_some(), "the undamped plate did not bounce");
}
