//! The named scenarios (tasks) and the scenario parameters: where an episode starts.

use crate::declare::{parameters, range, ANY};
use serde::{Deserialize, Serialize};

/// The named scenarios (docs/MODEL.md §3 and §6). `engagement` is the paper's (initial speeds given
/// directly); the others derive the initial speeds from the vehicle (see
/// [`ScenarioParams::vehicle_speed`]) and are meant for the map engine; their complete
/// presets are [`Params::for_task`](crate::scenario::params::Params::for_task) and `EnvConfig::for_task`.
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
crate::declare::any_value!(Task);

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
crate::declare::any_value!(InitialActuator);

parameters! {
    /// The engagement scenario: last phase of a gearshift.
    pub struct ScenarioParams {
        /// Engaged gear, 1-based index into `driveline.gear_ratios`. Default 2 (after a 1→2 upshift).
        gear: usize = 2, "–",
            range(1.0, 16.0, "-", "default 2; gearboxes have at most 16 gears");
        /// `T_e` \[N m\], engine torque held during the engagement. Default 100 (R: 50-150).
        engine_torque: f64 = 100.0, "R",
            range(-1000.0, 2000.0, "N m", "default 100; cars 50-400, trucks ≤ 2000");
        /// `ω_e(0)` \[rad/s\], engine speed at the start. Default 450 (R: 4300 rpm).
        engine_speed: f64 = 450.0, "R",
            range(1.0, 2000.0, "rad/s", "default 450 (4300 rpm)");
        /// `ω_rel(0) = ω_e − ω_c2` \[rad/s\]; positive after an upshift. Default 165 (R: 150-180).
        slip_speed: f64 = 165.0, "R",
            range(-2000.0, 2000.0, "rad/s", "default 165; within the engine's speeds");
        /// Initial actuator state. Default `open`.
        initial_actuator: InitialActuator = InitialActuator::Open, "–",
            ANY;
        /// The scenario. Default `engagement` (the paper's; the fields below are not used).
        task: Task = Task::Engagement, "–",
            ANY;
        /// `v` \[m/s\], vehicle speed at the start of a shift (`upshift`, `downshift`).
        /// Default 15 (R: 54 km/h).
        vehicle_speed: f64 = 15.0, "R",
            range(0.0, 100.0, "m/s", "default 15; 360 km/h at most");
        /// Driver demand `d` \[-\], pedal position in \[0, 1\] (see [`TorqueManagementParams`](crate::parts::tcu::TorqueManagementParams));
        /// map engine only. Default 0.6 (R: 30-100 %).
        demand: f64 = 0.6, "R",
            range(0.0, 1.0, "-", "a pedal position");
        /// Time over which the demand rises linearly from 0 to `demand` \[s\]; 0 = held from the
        /// start. Default 0 (R; the launch uses 0.2).
        demand_rise_time: f64 = 0.0, "R",
            range(0.0, 10.0, "s", "default 0; the launch uses 0.2");
    }
}
