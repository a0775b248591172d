//! Belleville hysteresis (docs/MODEL.md §2, eqs. 10 and 12): a quasi-static push and release of the
//! release bearing traces the loop, `f_be` outward, `f_bc` inward, and a stick band at the
//! reversal where the bearing holds still while its force crosses from one curve to the other;
//! and in the full plant driven open loop, `f_b` never leaves the band between the curves.

use env_core::params::InitialActuator;
use env_core::profile::{simulate_open_loop, CurrentProfile};
use env_core::{Params, PlantModel};

const PERIOD: f64 = 1e-3;

fn model() -> PlantModel {
    let mut p = Params::default();
    p.scenario.initial_actuator = InitialActuator::Closed;
    PlantModel::new(p, PERIOD).unwrap()
}

fn belleville_peak(m: &PlantModel) -> f64 {
    m.params()
        .actuator
        .belleville_engage
        .y
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max)
}

/// One bearing sub-step: position before and after, and the force it felt.
#[derive(Debug, Clone, Copy)]
struct Sample {
    x_old: f64,
    x: f64,
    f_b: f64,
}

/// Quasi-static push to `x_top` and release. A pressure ramp alone cannot hold the bearing on
/// the falling part of the curve (it snaps to the stop past the peak), so the chamber pressure
/// comes from a slow position servo: `A_c·p_2 = K·(x_ref − x) − D·v + f_mean(x_ref)`, clamped
/// at `p_2 ≥ 0`, with `x_ref` a triangle 0 → `x_top` → 0. The servo only sets the pressure;
/// the bearing, its hysteresis and its stops are the model's own `step_bearing`.
fn push_and_release(m: &PlantModel, x_top: f64, ramp_time: f64, h: f64) -> Vec<Sample> {
    let a = m.actuator();
    let area = a.piston_area();
    const K: f64 = 2e6; // N/m: stiffer than the steepest fall of f_be (≈ 1e5 N/m)
    const D: f64 = 2e3; // N s/m: damps the servo-bearing mode (≈ 2000 rad/s, ζ ≈ 0.7)
    let steps = (ramp_time / h).round() as usize;
    let hold = (0.2 / h).round() as usize;
    let mut s = a.bearing(0.0, 0.0, a.belleville(0.0).1);
    let mut out = Vec::with_capacity(2 * steps + hold);
    for k in 0..2 * steps + hold {
        let r = if k <= steps {
            k as f64 / steps as f64
        } else {
            (2.0 - k as f64 / steps as f64).max(0.0)
        };
        let x_ref = r * x_top;
        let force = K * (x_ref - s.x) - D * s.v + a.mean_belleville(x_ref);
        let p_2 = force.max(0.0) / area;
        let x_old = s.x;
        s = a.step_bearing(s, p_2, h, &mut ());
        out.push(Sample {
            x_old,
            x: s.x,
            f_b: s.f_b,
        });
    }
    out
}

#[test]
fn quasi_static_push_and_release_traces_the_loop() {
    let m = model();
    let a = m.actuator();
    let peak = belleville_peak(&m);
    let tol = 0.01 * peak;
    let x_top = 8.5e-3;
    let samples = push_and_release(&m, x_top, 2.0, 1e-5);

    let (mut n_out, mut n_in, mut worst_out, mut worst_in) = (0, 0, 0.0f64, 0.0f64);
    for s in &samples {
        let (f_be, f_bc) = a.belleville(s.x);
        if s.x > s.x_old {
            n_out += 1;
            worst_out = worst_out.max((s.f_b - f_be).abs());
        } else if s.x < s.x_old {
            n_in += 1;
            worst_in = worst_in.max((s.f_b - f_bc).abs());
        }
    }
    let x_max = samples.iter().map(|s| s.x).fold(0.0, f64::max);
    let x_end = samples.last().unwrap().x;
    println!(
        "push and release to {:.3} mm: {n_out} outward steps, max |f_b − f_be| = {worst_out:.3} N; \
         {n_in} inward steps, max |f_b − f_bc| = {worst_in:.3} N (tolerance {tol:.1} N); end at {:.4} mm",
        1e3 * x_max,
        1e3 * x_end
    );
    assert!(
        (x_max - x_top).abs() < 0.1e-3,
        "bearing reached {x_max:e} m, not ≈ {x_top:e}"
    );
    assert!(x_end < 1e-6, "bearing did not return: {x_end:e} m");
    assert!(n_out > 1000 && n_in > 1000, "{n_out} out, {n_in} in");
    assert!(
        worst_out <= tol,
        "outward f_b off f_be by {worst_out} N > {tol} N"
    );
    assert!(
        worst_in <= tol,
        "inward f_b off f_bc by {worst_in} N > {tol} N"
    );

    // Reversal: the steps between the last outward and the first inward step hold the bearing
    // still while f_b falls from f_be to f_bc.
    let last_out = samples.iter().rposition(|s| s.x > s.x_old).unwrap();
    let first_in = samples.iter().position(|s| s.x < s.x_old).unwrap();
    assert!(
        first_in > last_out + 1,
        "no stick band at the reversal (last out {last_out}, first in {first_in})"
    );
    let band = &samples[last_out + 1..first_in];
    let x_rev = samples[last_out].x;
    assert!(
        band.iter().all(|s| s.x == x_rev && s.x_old == x_rev),
        "bearing moved inside the stick band"
    );
    let (f_be, f_bc) = a.belleville(x_rev);
    let (f_first, f_last) = (band[0].f_b, band[band.len() - 1].f_b);
    println!(
        "reversal at {:.4} mm: held {} steps, f_b {f_first:.1} → {f_last:.1} N (f_be = {f_be:.1}, f_bc = {f_bc:.1})",
        1e3 * x_rev,
        band.len()
    );
    assert!(
        (f_first - f_be).abs() <= tol,
        "stick band starts at {f_first} N, f_be = {f_be} N"
    );
    assert!(
        (f_last - f_bc).abs() <= tol,
        "stick band ends at {f_last} N, f_bc = {f_bc} N"
    );
    assert!(
        band.windows(2).all(|w| w[1].f_b <= w[0].f_b + 1e-9),
        "f_b not monotone across the stick band"
    );
    assert!(
        band.iter()
            .all(|s| s.f_b >= f_bc - 1e-9 && s.f_b <= f_be + 1e-9),
        "f_b left [f_bc, f_be] inside the stick band"
    );
}

#[test]
fn plant_open_loop_stays_inside_the_band() {
    let m = model();
    let a = m.actuator();
    let tol = 0.01 * belleville_peak(&m);
    // Slow current ramp up to full current (bearing out to its stop), hold, ramp back to zero.
    let profile = CurrentProfile::new(vec![
        (0.0, 0.0),
        (0.05, 0.0),
        (0.65, 1.5),
        (0.8, 1.5),
        (1.4, 0.0),
        (1.8, 0.0),
    ])
    .unwrap();
    let states =
        simulate_open_loop(m.params().clone(), &profile, PERIOD, profile.duration()).unwrap();
    let mut worst = 0.0f64;
    let mut area = 0.0;
    for (k, s) in states.iter().enumerate() {
        let (f_be, f_bc) = a.belleville(s.x_c1);
        let outside = (f_bc - s.f_b).max(s.f_b - f_be);
        worst = worst.max(outside);
        assert!(
            outside <= tol,
            "t = {:.3} s: f_b = {} N outside [{f_bc}, {f_be}] N at x_c1 = {:e} m",
            k as f64 * PERIOD,
            s.f_b,
            s.x_c1
        );
        if k > 0 {
            let p = &states[k - 1];
            area += 0.5 * (p.f_b + s.f_b) * (s.x_c1 - p.x_c1);
        }
    }
    let x_max = states.iter().map(|s| s.x_c1).fold(0.0, f64::max);
    let x_end = states.last().unwrap().x_c1;
    // The loop between the curves over the travel covered.
    let n = 2000;
    let loop_area: f64 = (0..n)
        .map(|k| {
            let x = x_max * (k as f64 + 0.5) / n as f64;
            let (e, c) = a.belleville(x);
            (e - c) * x_max / n as f64
        })
        .sum();
    println!(
        "open loop: x_c1 0 → {:.3} → {:.4} mm, f_b at most {worst:.3} N outside the band; \
         ∮ f_b dx = {area:.3} J (area between the curves {loop_area:.3} J)",
        1e3 * x_max,
        1e3 * x_end
    );
    assert!(x_max > 8.5e-3 && x_end < 1e-4, "no full loop");
    assert!(area > 0.0, "loop area {area} J not positive");
    // A full out-and-back trip encloses the whole band (sampling at 1 ms costs little).
    assert!(
        (area / loop_area - 1.0).abs() < 0.05,
        "loop area {area} J vs {loop_area} J between the curves"
    );
}
