//! The named scenarios (tasks), each one preset in one place ([`Task::preset`]), and the
//! scenario parameters: where an episode starts.
//!
//! Adding a task is a variant of [`Task`] and its row in [`Task::preset`]: the parameters
//! (`Params::for_task`), the randomisation (`Randomization::for_task`), the env's options
//! (`EnvConfig::for_task`) and the baselines read it from there.

use crate::declare::{parameters, range, ANY};
use serde::{Deserialize, Serialize};

/// The named scenarios (docs/MODEL.md §3 and §6). `engagement` is the paper's (initial speeds given
/// directly); the others derive the initial speeds from the vehicle (see
/// [`ScenarioParams::vehicle_speed`]) and are meant for the map engine. Each one's preset is
/// [`Task::preset`].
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

/// Where an episode's speeds come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Start {
    /// `engine_speed` and `slip_speed` are given (the paper's engagement).
    Given,
    /// A shift into `gear` from gear `gear + from` (−1: an upshift, +1: a downshift): the
    /// engine turns at the vehicle's speed in the gear before, the disc in the new one.
    Shift {
        /// The gear before the shift, relative to the new one.
        from: isize,
    },
    /// The vehicle at rest, the engine at the idle governor's set-point.
    Standstill,
}

/// What a vehicle task sets beyond the default parameters (with the map engine).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehiclePreset {
    /// Engaged gear (1-based).
    pub gear: usize,
    /// `v` \[m/s\] at the start.
    pub vehicle_speed: f64,
    /// Driver demand `d` \[-\].
    pub demand: f64,
    /// Rise time of the demand \[s\] (0: held from the start).
    pub demand_rise_time: f64,
    /// Whether the TCU cuts and restores the engine torque around the shift.
    pub intervention: bool,
}

/// A vehicle task's own randomisation, drawn with the common ranges of
/// `Randomization::for_task` (oil, friction, clamp spring, mass, lining, kiss point).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskRanges {
    /// Gears to draw the engaged gear from.
    pub gears: &'static [usize],
    /// Engine speed before the shift \[rad/s\].
    pub shift_engine_speed: Option<[f64; 2]>,
    /// Driver's pedal position \[-\].
    pub demand: Option<[f64; 2]>,
    /// Road grade \[-\].
    pub grade: Option<[f64; 2]>,
    /// Probability that the driver is off the pedal.
    pub coasting_probability: Option<f64>,
}

/// How a timed baseline (backstepping) takes up the drive on a task, when it differs from its
/// defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TakeUp {
    /// Approach time \[s\]: how long the clutch waits before it closes.
    pub approach_time: f64,
    /// Ramp time \[s\] of the clamp-load reference.
    pub ramp_time: f64,
}

/// Everything a task presets: the scenario, the parameters, the randomisation, the episode and
/// the baselines' reading of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskPreset {
    /// Where the speeds come from.
    pub start: Start,
    /// The vehicle's preset; `None`: the default parameters (the paper's held torque).
    pub vehicle: Option<VehiclePreset>,
    /// The task's own ranges; `None`: the nominal ranges.
    pub ranges: Option<TaskRanges>,
    /// Episode time limit \[s\].
    pub time_limit: f64,
    /// The timed baselines' take-up; `None`: their defaults.
    pub take_up: Option<TakeUp>,
}

impl Task {
    /// Every task, in declaration order.
    pub const ALL: [Task; 4] = [
        Task::Engagement,
        Task::Upshift,
        Task::Downshift,
        Task::Launch,
    ];

    /// The task's serde name (`upshift`, …).
    pub fn name(self) -> String {
        crate::names::serde_name(&self)
    }

    /// Whether the task is a vehicle task (the map engine with the TCU, speeds from the vehicle).
    pub fn is_vehicle(self) -> bool {
        self.preset().vehicle.is_some()
    }

    /// The preset of the task (docs/MODEL.md §6):
    ///
    /// | task | gear | start | demand | time limit | randomisation (besides the common ranges) |
    /// |---|---|---|---|---|---|
    /// | `engagement` | the default parameters (held torque) | given | | 1.5 s | the nominal ranges |
    /// | `upshift` | 2 → 3 | 15 m/s (ω_e 440, ω_c2 280 rad/s) | 60 %, torque cut and synchronising request −30 N m, restored over 0.25 s | 1.5 s | into 2-4, ω_e before 300-600 rad/s, demand 30-100 % |
    /// | `downshift` | 4 → 3 | 15 m/s (ω_e 206, ω_c2 280 rad/s) | 60 % (power-on), no intervention | 1.5 s | into 2-3, ω_e before 150-330 rad/s, demand 30-100 %, coasting 30 % |
    /// | `launch` | 1 | at rest, engine at idle (84 rad/s) | 0 → 70 % in 0.2 s, no intervention | 3.5 s | gear 1, demand 50-100 %, grade 0-6 % |
    ///
    /// Every task starts with the actuator open.
    pub fn preset(self) -> TaskPreset {
        let ranges = TaskRanges {
            gears: &[],
            shift_engine_speed: None,
            demand: None,
            grade: None,
            coasting_probability: None,
        };
        let shift = VehiclePreset {
            gear: 3,
            vehicle_speed: 15.0,
            demand: 0.6,
            demand_rise_time: 0.0,
            intervention: true,
        };
        match self {
            Task::Engagement => TaskPreset {
                start: Start::Given,
                vehicle: None,
                ranges: None,
                time_limit: 1.5,
                take_up: None,
            },
            Task::Upshift => TaskPreset {
                start: Start::Shift { from: -1 },
                vehicle: Some(shift),
                ranges: Some(TaskRanges {
                    gears: &[2, 3, 4],
                    shift_engine_speed: Some([300.0, 600.0]),
                    demand: Some([0.3, 1.0]),
                    ..ranges
                }),
                time_limit: 1.5,
                take_up: None,
            },
            Task::Downshift => TaskPreset {
                start: Start::Shift { from: 1 },
                vehicle: Some(VehiclePreset {
                    intervention: false,
                    ..shift
                }),
                ranges: Some(TaskRanges {
                    gears: &[2, 3],
                    shift_engine_speed: Some([150.0, 330.0]),
                    demand: Some([0.3, 1.0]),
                    coasting_probability: Some(0.3),
                    ..ranges
                }),
                time_limit: 1.5,
                take_up: None,
            },
            // Every plant of the box can lock within the time limit: the smallest lock-up time
            // of an ideal launch (engine held at its best speed, the clutch passing its whole
            // torque) is 1.9 s at the worst corner (50 %, 6 %, 1700 kg), against 2.5 s for
            // 20 % on the flat and ∞ (the engine cannot lift the car) for 20-35 % on a 12 %
            // grade or any second-gear start below 50 % of the earlier box. The clutch waits
            // for the engine to rev up and takes up the drive slowly, so that the clamp load
            // does not outgrow the engine torque at idle.
            Task::Launch => TaskPreset {
                start: Start::Standstill,
                vehicle: Some(VehiclePreset {
                    gear: 1,
                    vehicle_speed: 0.0,
                    demand: 0.7,
                    demand_rise_time: 0.2,
                    intervention: false,
                }),
                ranges: Some(TaskRanges {
                    gears: &[1],
                    demand: Some([0.5, 1.0]),
                    grade: Some([0.0, 0.06]),
                    ..ranges
                }),
                time_limit: 3.5,
                take_up: Some(TakeUp {
                    approach_time: 0.35,
                    ramp_time: 0.7,
                }),
            },
        }
    }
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
