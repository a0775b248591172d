//! One plant: the whole signal chain of docs/MODEL.md §1 stepped over a control period.
//!
//! # Integration scheme
//! A control period (default 1 ms) is split into `n = ceil(period/max_substep)` equal
//! sub-steps `h` (default 25 µs). Each sub-step is a symmetric (Strang) composition: the
//! chain in signal order over `h/2`, then in reverse order over `h/2` with each part's
//! adjoint step, so that every first-order error of the first half is cancelled by the
//! second and the sub-step is second order. Each part gets the treatment its stiffness
//! calls for:
//!
//! 1. solenoid: exact (linear, current held);
//! 2. spool, bearing, plate, driveline shafts: Störmer-Verlet (kick-drift, then drift-kick),
//!    damping implicit in the first kick and explicit in the last (together trapezoidal),
//!    inelastic stops that also hold the velocity in the second kick;
//! 3. line: exact step of its modes with the outlet pressure held and the inlet flow
//!    varying linearly over the half step (first-order hold, [`crate::parts::line`]); the inlet
//!    flow's end value is solved *implicitly* against the end pressure, because the
//!    orifice-line loop is stiff when the pressure drop is small (time constant ≈ 1 µs); in
//!    the second half the spool drifts before the line so that the orifice sees the
//!    end-of-step opening;
//! 4. chamber: explicit, charged with exactly the volume the piston swept over the
//!    sub-step (bearing velocity times `h/2` in the first half, the rest of the actual
//!    displacement in the second): the bearing's stop then cannot spill or create fluid;
//! 5. Belleville hysteresis band: Moreau time-stepping in both bearing kicks; the force
//!    passed to the plate is the band edge at the bearing's new position;
//! 6. clutch torque: solved implicitly in the slip in both driveline kicks (the stick band
//!    is stiff); the reported `T_c` is the friction law at the end-of-step slip and load.
//!
//! The parts that are stiff for an explicit method (orifice-line loop, stick band) are
//! implicit and L-stable, so nothing rings; the others are resolved (fastest: the
//! chamber-bearing oscillator at ≈ 10⁴ rad/s, `h/2·ω` ≈ 0.12). Measured on the Fig. 6
//! profile (`tests/convergence.rs`), halving the default `h` changes every signal by at most
//! 0.067 % of its range (the bearing velocity at its stop) and `h/16` by at most 0.089 %;
//! with the former first-order scheme at `h` = 10 µs (same cost as 20 µs here) the impacts
//! cost 0.2-1.6 % per halving. What made the difference: the adjoint second half, the
//! displacement-consistent chamber (the water hammer when the bearing hits its stop), and
//! handing the plate the Belleville force of the bearing's new position.
//!
//! Multi-rate: the driveline and the engine are stepped with `H = k·h` (default `k = 2`,
//! `numerics.max_driveline_substep`), after the `k` chain sub-steps they span, under the mean of
//! those sub-steps' clamp loads; the chain does not depend on them, so nothing else passes
//! between the two, and `k = 1` is the single-rate scheme bit for bit. Against `k = 1` no
//! signal moves by more than 0.035 % of its range (`tests/convergence.rs`); the step saves 10 %
//! of the instructions per env-step.
//!
//! Settled chain: the actuation chain (solenoid to plate) does not depend on the driveline, so
//! when a period's first sub-step moves none of its values by more than
//! `numerics.settle_tolerance` times the value's observation scale, the chain is held for the
//! rest of the period and only the driveline and engine are stepped ([`ChainStep::Held`]);
//! decided from the period's start state alone, so independent of thread count and layout.
//!
//! Lanes: the sub-step ([`SubStep`]) is generic over [`Real`](crate::numeric::Real), so one source steps one env
//! (`f64`) or a group of envs in lanes ([`Lanes`](crate::numeric::Lanes), see [`crate::numeric`]); each lane's result
//! is bit for bit the env's alone. The batch steps whole groups in lanes (`LaneGroup`), the
//! rest one by one.
//!
//! Values below 1e-150 are flushed to zero after each period ([`PlantModel::step`]):
//! decaying hydraulic states would otherwise sink into subnormal numbers, ≈ 20× slower.

pub mod batch;
mod lane_group;
pub(crate) mod model;
pub mod open_loop;
mod settle;
mod start;
pub mod state;
mod substep;
mod work;

pub use model::PlantModel;
pub use settle::ChainStep;
pub use state::{Part, PlantState, StateVariable, LINE_MODE_UNITS};
pub use substep::SubStep;
