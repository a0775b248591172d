//! The named scenarios (tasks) and the scenario parameters: where an episode starts.

use serde::{Deserialize, Serialize};

/// The named scenarios (docs/MODEL.md §3 and §6). `engagement` is the paper's (initial speeds given
/// directly); the others derive the initial speeds from the vehicle (see
/// [`ScenarioParams::vehicle_speed`]) and are meant for the map engine; their complete
/// presets are [`Params::for_task`](crate::scenario::params::Params::for_task) and [`crate::EnvConfig::for_task`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Task {
    /// The paper's last phase of a gearshift: `engine_speed` and `slip_speed` given. Default.
    #[default]
    Engagement,
    /// Upshift `gear − 1 → gear`: `ω_e = v·i_{gear−1}·i_f/r_w`, `ω_c2 = v·i_gear·i_f/r_w`.
    Upshift,
    /// Downshift `gear + 1 → gear`: `ω_e = v·i_{gear+1}·i_f/r_w`, `ω_c2 = v·i_gear·i_f/r_w`
    /// (the disc is faster); power-on with a driver demand, coasting without.
    Downshift,
    /// Launch from standstill: vehicle at rest in `gear` (1 or 2), engine at the idle
    /// governor's set-point, driver demand rising over `demand_rise_time`.
    Launch,
}

/// Where the actuator starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InitialActuator {
    /// Closed: no current, no pressure, bearing at rest on its 0 stop, plate clamped by the
    /// cushion spring (the start of the open-loop validation profile).
    Closed,
    /// Fully open: valve on its fill stop, chamber at supply pressure, bearing on its 9 mm stop.
    Open,
    /// Pre-filled: valve in its dead zone holding the bearing where the plate just touches
    /// the lining (`x_c2 = x_kiss`, `n_c = 0`), as AMTs do during synchronisation.
    KissPoint,
}

/// The engagement scenario: last phase of a gearshift.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScenarioParams {
    /// Engaged gear, 1-based index into `driveline.gear_ratios`. Default 2 (after a 1→2 upshift).
    pub gear: usize,
    /// `T_e` \[N m\], engine torque held during the engagement. Default 100 (R: 50-150).
    pub engine_torque: f64,
    /// `ω_e(0)` \[rad/s\], engine speed at the start. Default 450 (R: 4300 rpm).
    pub engine_speed: f64,
    /// `ω_rel(0) = ω_e − ω_c2` \[rad/s\]; positive after an upshift. Default 165 (R: 150-180).
    pub slip_speed: f64,
    /// Initial actuator state. Default `open`.
    pub initial_actuator: InitialActuator,
    /// The scenario. Default `engagement` (the paper's; the fields below are not used).
    pub task: Task,
    /// `v` \[m/s\], vehicle speed at the start of a shift (`upshift`, `downshift`).
    /// Default 15 (R: 54 km/h).
    pub vehicle_speed: f64,
    /// Driver demand `d` \[-\], pedal position in \[0, 1\] (see [`TorqueManagementParams`](crate::parts::tcu::TorqueManagementParams));
    /// map engine only. Default 0.6 (R: 30-100 %).
    pub demand: f64,
    /// Time over which the demand rises linearly from 0 to `demand` \[s\]; 0 = held from the
    /// start. Default 0 (R; the launch uses 0.2).
    pub demand_rise_time: f64,
}

impl Default for ScenarioParams {
    fn default() -> Self {
        Self {
            gear: 2,
            engine_torque: 100.0,
            engine_speed: 450.0,
            slip_speed: 165.0,
            initial_actuator: InitialActuator::Open,
            task: Task::Engagement,
            vehicle_speed: 15.0,
            demand: 0.6,
            demand_rise_time: 0.0,
        }
    }
}
