//! The four consistency checks of the default parameter set (docs/MODEL.md §4, the numbered list
//! after the table): no-pressure clamp and torque capacity, full opening at supply pressure,
//! a unique plate equilibrium, and the falling (negative-stiffness) part of the Belleville curve.
//! Each uses the model's own parts (`PlantModel::plate`, `actuator`, `friction`), not copies of
//! the formulas.

use env_core::params::InitialActuator;
use env_core::{Params, PlantModel, PlantState, Randomization};

const PERIOD: f64 = 1e-3;

fn model(initial: InitialActuator) -> PlantModel {
    let mut p = Params::default();
    p.scenario.initial_actuator = initial;
    PlantModel::new(p, PERIOD).unwrap()
}

/// Every state of `periods` control periods at constant current `i_c`, starting from the
/// model's initial state (included).
fn simulate(m: &PlantModel, i_c: f64, periods: usize) -> Vec<PlantState> {
    let mut s = m.initial_state();
    let mut out = vec![s];
    for _ in 0..periods {
        m.step(&mut s, i_c);
        out.push(s);
    }
    out
}

/// The largest engine torque of the scenarios [N m]: the top of the randomised range (docs/MODEL.md
/// §4 gives 50-150 N m) and never below the default scenario's.
fn largest_engine_torque() -> f64 {
    let [_, hi] = Randomization::nominal()
        .engine_torque
        .expect("the nominal ranges randomise T_e");
    hi.max(Params::default().scenario.engine_torque)
}

/// Check 1: with no current and no pressure the bearing rests at 0 and the cushion spring
/// clamps the plate with 4.5-5 kN, enough for 1.3 × the largest engine torque at the lowest μ.
#[test]
fn no_pressure_clamps_with_enough_capacity() {
    let m = model(InitialActuator::Closed);
    let zero = m.params().solenoid.current_min;
    assert_eq!(zero, 0.0, "the default current range starts at 0 A");
    let states = simulate(&m, zero, 500);
    let end = states.last().unwrap();
    let x_c1_max = states.iter().map(|s| s.x_c1.abs()).fold(0.0, f64::max);
    let p_2_max = states.iter().map(|s| s.p_2).fold(0.0, f64::max);
    let kiss = m.params().plate.kiss_travel;
    let f = m.friction().params();
    // μ over the slip range of the scenarios (up to 200 rad/s): its minimum, at zero slip for
    // the default rising μ(v).
    let mu_min = (0..=2000)
        .map(|k| f.mu(0.1 * k as f64))
        .fold(f64::INFINITY, f64::min);
    let capacity = f.radius * mu_min * end.n_c;
    let t_max = largest_engine_torque();
    println!(
        "no pressure, 0.5 s: max |x_c1| = {x_c1_max:e} m, max p_2 = {p_2_max:e} Pa, x_c2 = {:.4} mm, \
         n_c = {:.1} N, μ_min = {mu_min:.4}, R·μ_min·n_c = {capacity:.1} N m vs 1.3 × {t_max} = {:.1} N m",
        1e3 * end.x_c2,
        end.n_c,
        1.3 * t_max
    );
    assert!(x_c1_max < 1e-9, "bearing left its 0 stop: {x_c1_max:e} m");
    assert!(end.v_c1 == 0.0, "bearing moving at rest: {} m/s", end.v_c1);
    assert!(
        end.x_c2 < kiss,
        "plate not in contact: x_c2 = {:e}",
        end.x_c2
    );
    assert!(
        (4.5e3..=5.0e3).contains(&end.n_c),
        "clamp load {:.1} N outside 4.5-5 kN",
        end.n_c
    );
    // The plate settles: the last 100 ms hold the clamp load to 0.1 %.
    let tail = &states[states.len() - 100..];
    let (lo, hi) = tail.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), s| {
        (lo.min(s.n_c), hi.max(s.n_c))
    });
    assert!(
        hi - lo < 1e-3 * end.n_c,
        "clamp load still moving: {lo}..{hi} N"
    );
    assert!(
        capacity >= 1.3 * t_max,
        "torque capacity {capacity:.1} N m < 1.3 × {t_max} N m"
    );
}

/// Check 2: supply pressure pushes the bearing over the Belleville peak to full travel, where
/// the lever force lifts the plate clear of the lining with margin; full current opens it.
#[test]
fn supply_pressure_opens_fully() {
    let m = model(InitialActuator::Closed);
    let a = m.actuator();
    let ap = &m.params().actuator;
    let p_s = m.params().valve.supply_pressure;
    let peak = ap
        .belleville_engage
        .y
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let push = ap.piston_area * p_s;
    let (f_be, f_bc) = a.belleville(ap.bearing_travel);
    let kiss = m.params().plate.kiss_travel;
    let f_cu = m.plate().cushion(kiss);
    let c_r = ap.lever_ratio;
    println!(
        "A_c·p_s = {push:.1} N vs Belleville peak {peak:.1} N; at full travel c_r·f_be = {:.1} N, \
         c_r·f_bc = {:.1} N vs f_cu(x_kiss) = {f_cu:.1} N (margins {:.1} %, {:.1} %)",
        c_r * f_be,
        c_r * f_bc,
        100.0 * (c_r * f_be / f_cu - 1.0),
        100.0 * (c_r * f_bc / f_cu - 1.0)
    );
    assert!(
        push > peak,
        "A_c·p_s = {push} N does not exceed the peak {peak} N"
    );
    for (name, f_b) in [("f_be", f_be), ("f_bc", f_bc)] {
        assert!(
            c_r * f_b >= 1.2 * f_cu,
            "c_r·{name}(x_c1,max) = {} N is not 20 % above f_cu(x_kiss) = {f_cu} N",
            c_r * f_b
        );
    }
    let states = simulate(&m, m.params().solenoid.current_max, 500);
    let end = states.last().unwrap();
    println!(
        "full current, 0.5 s: x_c1 = {:.3} mm, p_2 = {:.2} bar, x_c2 = {:.3} mm, n_c = {} N",
        1e3 * end.x_c1,
        1e-5 * end.p_2,
        1e3 * end.x_c2,
        end.n_c
    );
    assert_eq!(end.n_c, 0.0, "clamp load left under full current");
    assert!(end.x_c2 > kiss, "plate at {:e} m, not clear", end.x_c2);
    assert!(
        (end.x_c1 - ap.bearing_travel).abs() < 1e-6,
        "bearing at {:e} m, not at full travel",
        end.x_c1
    );
}

/// Check 3: `f_cu` rises with `x_c2`, `k_2 > f_cu(0)`, and for every bearing force from 0 to
/// the Belleville peak the net plate force falls monotonically in `x_c2`, so there is exactly
/// one equilibrium (possibly on the lift stop), and [`env_core::plate::Plate::equilibrium`]
/// finds it.
#[test]
fn unique_plate_equilibrium() {
    let m = model(InitialActuator::Closed);
    let plate = m.plate();
    let pp = &m.params().plate;
    let cushion = &pp.cushion;
    for w in cushion.y.windows(2) {
        assert!(w[1] > w[0], "cushion table not strictly increasing: {w:?}");
    }
    let f_cu0 = plate.cushion(0.0);
    assert!(
        pp.k2() > f_cu0,
        "k_2 = {} N does not exceed f_cu(0) = {f_cu0} N",
        pp.k2()
    );
    let peak = m
        .params()
        .actuator
        .belleville_engage
        .y
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    const NX: usize = 4000;
    const NF: usize = 220;
    let stop = pp.lift_stop;
    let mut on_stop = 0;
    for i in 0..=NF {
        let f_b = peak * i as f64 / NF as f64;
        let net = |x: f64| plate.net_force(x, f_b);
        let mut crossings = 0;
        let mut prev = net(0.0);
        assert!(prev > 0.0, "f_b = {f_b}: plate pushed below x_c2 = 0");
        for k in 1..=NX {
            let x = stop * k as f64 / NX as f64;
            let f = net(x);
            assert!(
                f < prev,
                "f_b = {f_b:.1} N: net plate force not falling at x_c2 = {x:e} m ({prev} → {f})"
            );
            if prev > 0.0 && f <= 0.0 {
                crossings += 1;
            }
            prev = f;
        }
        let eq = plate.equilibrium(f_b);
        if crossings == 0 {
            // Net force still lifting at the stop: the one equilibrium is the stop itself.
            on_stop += 1;
            assert_eq!(
                eq, stop,
                "f_b = {f_b:.1} N: equilibrium should be the lift stop"
            );
        } else {
            assert_eq!(crossings, 1, "f_b = {f_b:.1} N: {crossings} equilibria");
            assert!(
                net(eq).abs() < 1e-6 * pp.k2(),
                "f_b = {f_b:.1} N: equilibrium {eq:e} m leaves {} N",
                net(eq)
            );
        }
    }
    println!(
        "unique plate equilibrium for {} bearing forces in 0..{peak:.0} N ({on_stop} on the lift stop)",
        NF + 1
    );
}

/// Check 4: the Belleville engage curve falls past its peak (negative stiffness), the reason the
/// backstepping loop closes on bearing position.
#[test]
fn belleville_has_falling_part_past_peak() {
    let m = model(InitialActuator::Closed);
    let ap = &m.params().actuator;
    for (name, t) in [
        ("belleville_engage", &ap.belleville_engage),
        ("belleville_disengage", &ap.belleville_disengage),
    ] {
        let (k_max, _) =
            t.y.iter().enumerate().fold(
                (0, f64::NEG_INFINITY),
                |m, (k, &y)| {
                    if y > m.1 {
                        (k, y)
                    } else {
                        m
                    }
                },
            );
        assert!(
            k_max + 1 < t.y.len(),
            "{name}: peak at the last breakpoint, no falling part"
        );
        let (k_min, slope) = (k_max..t.y.len() - 1)
            .map(|k| (k, (t.y[k + 1] - t.y[k]) / (t.x[k + 1] - t.x[k])))
            .fold(
                (0, f64::INFINITY),
                |m, (k, s)| if s < m.1 { (k, s) } else { m },
            );
        println!(
            "{name}: peak {:.1} N at {:.2} mm, steepest fall {:.3e} N/m on {:.2}-{:.2} mm",
            t.y[k_max],
            1e3 * t.x[k_max],
            slope,
            1e3 * t.x[k_min],
            1e3 * t.x[k_min + 1]
        );
        assert!(slope < 0.0, "{name}: no negative stiffness after the peak");
        // The falling part lies inside the bearing travel, where the bearing can reach it.
        assert!(t.x[k_min] < ap.bearing_travel);
    }
}
