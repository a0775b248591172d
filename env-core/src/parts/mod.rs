//! The physical parts, one module each, in signal order: [`solenoid`] → [`valve`] (spool,
//! orifices) → [`line`](mod@line) → [`actuator`] (chamber, bearing, Belleville hysteresis) →
//! [`plate`] (clamp load) → [`friction`] → [`driveline`]; the oil ([`fluid`]) they share, the
//! engine ([`engine`]) and the TCU's torque management ([`tcu`]) that feed the flywheel, and
//! the lining's heat ([`thermal`]). Each owns its parameters (with units, defaults and
//! provenance), its evolving state and its step; none knows the plant that chains them.

pub mod actuator;
pub mod driveline;
pub mod engine;
pub mod fluid;
pub mod friction;
pub mod line;
pub mod plate;
pub mod solenoid;
pub mod tcu;
pub mod thermal;
pub mod valve;
