//! Lock-up (stick) of the friction law (docs/MODEL.md §2, eqs. 14-16, and the lock-up metric of
//! §5): when the clamp capacity exceeds the engine torque, the slip falls into the stick band,
//! stays there, and the clutch torque settles without chatter (the stick band is stiff and
//! solved implicitly: it must never ring).

use env_core::params::InitialActuator;
use env_core::{Params, PlantModel, PlantState};

const PERIOD: f64 = 1e-3;
const PERIODS: usize = 1500;
/// After lock-up, the settle time before the no-chatter checks [s].
const SETTLE: f64 = 0.3;

struct Lock {
    /// Period index of the first state inside the stick band.
    k_lock: usize,
    states: Vec<PlantState>,
}

/// Clamped (closed actuator) at zero current, slipping at the scenario's initial slip.
fn run(substep_divisor: f64) -> (PlantModel, Lock) {
    let mut p = Params::default();
    p.scenario.initial_actuator = InitialActuator::Closed;
    p.numerics.max_substep /= substep_divisor;
    let m = PlantModel::new(p, PERIOD).unwrap();
    let mut s = m.initial_state();
    let mut states = vec![s];
    for _ in 0..PERIODS {
        m.step(&mut s, 0.0);
        states.push(s);
    }
    let w0 = m.friction().params().stick_speed;
    let k_lock = states
        .iter()
        .position(|s| (s.omega_e - s.omega_c2).abs() < w0)
        .expect("never entered the stick band");
    (m, Lock { k_lock, states })
}

#[test]
fn locks_up_and_holds_without_chatter() {
    let (m, lock) = run(1.0);
    let p = m.params();
    let t_e = p.scenario.engine_torque;
    let w0 = p.friction.stick_speed;
    let s0 = &lock.states[0];
    let capacity = m.friction().slip_capacity(w0, s0.n_c, t_e);
    assert!(
        capacity > t_e,
        "test premise: capacity {capacity} N m must exceed T_e = {t_e} N m"
    );
    let slip = |s: &PlantState| s.omega_e - s.omega_c2;
    let t_lock = lock.k_lock as f64 * PERIOD;
    // Once in the band, the slip stays there to the end.
    let escaped = lock.states[lock.k_lock..]
        .iter()
        .position(|s| slip(s).abs() >= w0);
    let k_settle = lock.k_lock + (SETTLE / PERIOD).round() as usize;
    assert!(
        k_settle + 100 < lock.states.len(),
        "lock-up at {t_lock} s leaves no settle window"
    );
    let settled = &lock.states[k_settle..];
    let sign = slip(&settled[0]).signum();
    let sign_changes = settled.iter().filter(|s| slip(s).signum() != sign).count();
    let max_jump = settled
        .windows(2)
        .map(|w| (w[1].t_c - w[0].t_c).abs())
        .fold(0.0, f64::max);
    let (t_lo, t_hi) = settled
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
            (lo.min(s.t_c), hi.max(s.t_c))
        });
    let (w_lo, w_hi) = settled
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
            (lo.min(slip(s)), hi.max(slip(s)))
        });
    println!(
        "initial slip {:.1} rad/s, capacity at the band edge {capacity:.1} N m, T_e = {t_e} N m",
        slip(s0)
    );
    println!(
        "lock-up at t = {t_lock:.3} s; after t = {:.3} s: slip {w_lo:.4}..{w_hi:.4} rad/s, \
         T_c {t_lo:.2}..{t_hi:.2} N m, largest per-period change of T_c {max_jump:.3} N m, \
         slip sign changes {sign_changes}",
        k_settle as f64 * PERIOD
    );
    assert!(
        escaped.is_none(),
        "slip left the stick band at t = {:.3} s",
        (lock.k_lock + escaped.unwrap_or(0)) as f64 * PERIOD
    );
    assert!(t_lock < 1.0, "lock-up only at {t_lock} s");
    assert_eq!(sign_changes, 0, "slip changed sign after settling");
    assert!(
        max_jump < 0.05 * t_e,
        "T_c jumps by {max_jump} N m in one period (chatter; limit 5 % of T_e)"
    );
    // The band T_c stays in: it carries the engine torque with a decaying shuffle, never
    // reaching the band edge (which would let the slip escape) and never reversing.
    assert!(
        t_lo > 0.0 && t_hi < capacity,
        "T_c {t_lo}..{t_hi} N m leaves (0, {capacity}) N m"
    );
    // Held lock (docs/MODEL.md §5): mean clutch torque over the last 0.2 s carries T_e minus what
    // accelerates the engine, within 5 %.
    let tail = &lock.states[lock.states.len() - 201..];
    let mean_tc = tail.iter().map(|s| s.t_c).sum::<f64>() / tail.len() as f64;
    let alpha_e = (tail[200].omega_e - tail[0].omega_e) / (200.0 * PERIOD);
    let expected = t_e - p.driveline.engine_inertia * alpha_e;
    println!("last 0.2 s: mean T_c = {mean_tc:.2} N m, T_e − J_e·ω̇_e = {expected:.2} N m");
    assert!(
        (mean_tc - expected).abs() < 0.05 * t_e,
        "mean T_c {mean_tc} N m vs {expected} N m"
    );
}

#[test]
fn smaller_substep_gives_the_same_lock() {
    let (_, a) = run(1.0);
    let (_, b) = run(4.0);
    let (ta, tb) = (a.k_lock as f64 * PERIOD, b.k_lock as f64 * PERIOD);
    let (ea, eb) = (a.states.last().unwrap(), b.states.last().unwrap());
    println!(
        "h: lock at {ta:.3} s, final T_c {:.3} N m, slip {:.5} rad/s; h/4: lock at {tb:.3} s, \
         final T_c {:.3} N m, slip {:.5} rad/s",
        ea.t_c,
        ea.omega_e - ea.omega_c2,
        eb.t_c,
        eb.omega_e - eb.omega_c2
    );
    assert!((ta - tb).abs() <= 2.0 * PERIOD, "lock at {ta} s vs {tb} s");
    assert!(
        (ea.t_c - eb.t_c).abs() < 0.01 * ea.t_c.abs(),
        "final T_c {} vs {} N m",
        ea.t_c,
        eb.t_c
    );
    let w0 = Params::default().friction.stick_speed;
    assert!(b.states[b.k_lock..]
        .iter()
        .all(|s| (s.omega_e - s.omega_c2).abs() < w0));
}
