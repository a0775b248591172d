//! The scenario: the parameters of a plant assembled from its parts' ([`params`]), the tasks
//! ([`task`]), the domain randomisation ([`randomization`]) and the coil-current profiles of
//! open-loop runs ([`profile`]).

pub mod params;
pub mod profile;
pub mod randomization;
pub mod task;
