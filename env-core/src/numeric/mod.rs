//! The numerical machinery below the parts: numbers of one env or of a group of envs in lanes
//! ([`number`]), the measured curves ([`table`]), the look-ups of both ([`real`]) and the
//! gathering of per-env values into lanes ([`lanes`]).

pub mod lanes;
pub mod number;
pub mod real;
pub mod table;

pub(crate) use lanes::gather_fields;
pub use lanes::Gather;
pub use number::{LaneMask, Lanes, Number, PerLane, SameBits};
pub use real::Real;
pub use table::{Table, TablePair};
