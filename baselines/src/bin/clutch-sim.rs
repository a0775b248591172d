//! `clutch-sim`: command line of the clutch simulator.
//!
//! Errors print one line on stderr and exit with code 2.
#![allow(rustdoc::broken_intra_doc_links)] // the doc comments are clap's --help text, not rustdoc

use clap::{Parser, Subcommand, ValueEnum};
use env_core::params::{Format, InitialActuator, Task};
use env_core::profile::{simulate_open_loop, CurrentProfile};
use env_core::{
    ActionMode, AutoReset, EnvConfig, EpisodeSummary, Error, Params, PlantState, Randomization,
};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// Simulator of an electrohydraulically actuated dry clutch (see docs/MODEL.md).
#[derive(Parser, Debug)]
#[command(name = "clutch-sim", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Print the default parameters (units and provenance are in the env-core docs).
    Params {
        /// Output format.
        #[arg(long, value_enum, default_value_t = FormatArg::Toml)]
        format: FormatArg,
    },
    /// Drive the plant open loop with a coil-current profile and write the trajectory as CSV.
    ///
    /// Columns and units: t [s], i_c [A], f_m [N], x_v [m], v_v [m/s], q_1 [m^3/s], p_1 [Pa],
    /// q_2 [m^3/s], p_2 [Pa], x_c1 [m], v_c1 [m/s], f_b [N], x_c2 [m], v_c2 [m/s], n_c [N],
    /// mu [-], T_c [N m], omega_e, omega_c2, omega_g, omega_w [rad/s], theta_cg, theta_gw [rad].
    OpenLoop {
        /// Built-in profile name (`fig6`), or a CSV file with columns `t,i_c` [s, A].
        #[arg(long, default_value = "fig6")]
        profile: String,
        /// Parameter file (.toml or .json); missing fields keep their defaults.
        #[arg(long)]
        params: Option<PathBuf>,
        /// Initial actuator state.
        #[arg(long, value_enum, default_value_t = InitialArg::Closed)]
        initial: InitialArg,
        /// Control period [s]: the current is held over each period, one CSV row per period.
        #[arg(long, default_value_t = 1e-3)]
        period: f64,
        /// Duration [s]; defaults to the profile's last sample time.
        #[arg(long)]
        duration: Option<f64>,
        /// Output CSV file; `-` writes to stdout.
        #[arg(long, default_value = "-")]
        out: String,
    },
    /// Run one engagement with a baseline controller; print its metrics as JSON and write the
    /// trajectory (the open-loop columns plus `n_cd` [N], the clamp-load reference, empty
    /// where the controller has none).
    Engage {
        /// Baseline controller.
        #[arg(long, value_enum, default_value_t = ControllerArg::Backstepping)]
        controller: ControllerArg,
        /// Parameter file (.toml or .json); missing fields keep their defaults.
        #[arg(long)]
        params: Option<PathBuf>,
        /// Environment config file (JSON, the fields of env_core::EnvConfig); `--params`
        /// overrides its `params`.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Seed of the env's generator (randomisation, sensor noise).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Task (scenario preset, docs/MODEL.md §6): engagement (the paper's; default, or the config file's `task`), upshift,
        /// downshift, launch.
        #[arg(long, value_enum)]
        task: Option<TaskArg>,
        /// Draw the plant from the task's randomisation ranges.
        #[arg(long)]
        randomize: bool,
        /// Initial actuator state.
        #[arg(long, value_enum, default_value_t = InitialArg::Open)]
        initial: InitialArg,
        /// Output CSV file for the trajectory (none if absent).
        #[arg(long)]
        out: Option<String>,
    },
    /// Run every baseline on the nominal plant and on N randomised plants (nominal ranges)
    /// and print Markdown tables of success rates and metrics (mean / median / p95).
    Compare {
        /// Task (scenario preset, docs/MODEL.md §6): engagement (the paper's, default), upshift,
        /// downshift, launch.
        #[arg(long, value_enum, default_value_t = TaskArg::Engagement)]
        task: TaskArg,
        /// Number of randomised plants.
        #[arg(long, default_value_t = 200)]
        n: usize,
        /// Seed of the randomised set.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Initial actuator state.
        #[arg(long, value_enum, default_value_t = InitialArg::Open)]
        initial: InitialArg,
        /// Also write the reports as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// Print a held-out scenario set as JSON: the nominal plant, then N plants drawn from the
    /// nominal randomisation ranges with `--seed` (each entry holds the complete parameters).
    Scenarios {
        /// Task (scenario preset, docs/MODEL.md §6): engagement (the paper's, default), upshift,
        /// downshift, launch.
        #[arg(long, value_enum, default_value_t = TaskArg::Engagement)]
        task: TaskArg,
        /// Number of randomised plants.
        #[arg(long, default_value_t = 100)]
        n: usize,
        /// Seed of the draws.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Initial actuator state of every scenario.
        #[arg(long, value_enum, default_value_t = InitialArg::Open)]
        initial: InitialArg,
    },
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
enum ControllerArg {
    Backstepping,
    Ramp,
    Pi,
}

impl ControllerArg {
    fn name(self) -> &'static str {
        match self {
            ControllerArg::Backstepping => "backstepping",
            ControllerArg::Ramp => "ramp",
            ControllerArg::Pi => "pi",
        }
    }
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
enum TaskArg {
    Engagement,
    Upshift,
    Downshift,
    Launch,
}

impl TaskArg {
    fn task(self) -> Task {
        match self {
            TaskArg::Engagement => Task::Engagement,
            TaskArg::Upshift => Task::Upshift,
            TaskArg::Downshift => Task::Downshift,
            TaskArg::Launch => Task::Launch,
        }
    }
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum FormatArg {
    Toml,
    Json,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum InitialArg {
    Closed,
    Open,
    KissPoint,
}

/// The CSV columns: every observed plant variable of the parts `params` enables (the map
/// engine's after the core ones), in storage order (SI units).
fn columns(params: &Params) -> impl Iterator<Item = &'static str> + '_ {
    PlantState::VARIABLES
        .iter()
        .filter(|v| v.observed.is_some() && v.part.enabled(params))
        .map(|v| v.name)
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            let msg = e.to_string();
            let first = msg.lines().next().unwrap_or("invalid arguments");
            eprintln!("clutch-sim: {}", first.trim_start_matches("error: "));
            return ExitCode::from(2);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("clutch-sim: {}", e.to_string().replace('\n', " "));
            ExitCode::from(2)
        }
    }
}

fn load_params(path: Option<&PathBuf>) -> Result<Params, Error> {
    path.map_or_else(|| Ok(Params::default()), Params::from_file)
}

fn run(cli: Cli) -> Result<(), Error> {
    match cli.command {
        Command::Params { format } => {
            let f = match format {
                FormatArg::Toml => Format::Toml,
                FormatArg::Json => Format::Json,
            };
            println!("{}", Params::default().to_string_as(f));
            Ok(())
        }
        Command::OpenLoop {
            profile,
            params,
            initial,
            period,
            duration,
            out,
        } => {
            let mut p = load_params(params.as_ref())?;
            p.scenario.initial_actuator = initial.actuator();
            let profile = if env_core::profile::BUILTIN_PROFILES.contains(&profile.as_str()) {
                CurrentProfile::builtin(&profile)?
            } else {
                let text = std::fs::read_to_string(&profile).map_err(|source| Error::Io {
                    path: profile.clone(),
                    source,
                })?;
                CurrentProfile::from_csv(&text)
                    .map_err(|e| Error::input(profile.clone(), e.to_string()))?
            };
            let duration = duration.unwrap_or(profile.duration());
            let states = simulate_open_loop(p.clone(), &profile, period, duration)?;
            write_csv(&out, &p, &states)
        }
        Command::Engage {
            controller,
            params,
            config,
            task,
            seed,
            randomize,
            initial,
            out,
        } => {
            let task_name = task.map(|t| env_core::names::serde_name(&t.task()));
            let mut cfg = match &config {
                Some(path) => {
                    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
                        path: path.display().to_string(),
                        source,
                    })?;
                    let bad = |e: Error| Error::input(path.display().to_string(), e.to_string());
                    let mut value: serde_json::Value = serde_json::from_str(&text)
                        .map_err(|e| Error::input(path.display().to_string(), e.to_string()))?;
                    if let (Some(name), Some(obj)) = (&task_name, value.as_object_mut()) {
                        obj.insert("task".into(), name.clone().into());
                    }
                    EnvConfig::from_json(&value.to_string()).map_err(bad)?
                }
                None => EnvConfig::for_task(task.map_or(Task::Engagement, TaskArg::task)),
            };
            if params.is_some() {
                cfg.params = load_params(params.as_ref())?;
            }
            cfg.params.scenario.initial_actuator = initial.actuator();
            if randomize {
                cfg.randomization = Randomization::for_task(cfg.task);
            }
            cfg.action_mode = ActionMode::Residual;
            cfg.residual_controller = controller.name().into();
            cfg.autoreset = AutoReset::Disabled;
            cfg.threads = 1;
            let params = cfg.params.clone();
            let (summary, states, refs) = engage(cfg, seed)?;
            println!(
                "{}",
                serde_json::to_string_pretty(&summary).expect("summary serialises")
            );
            if let Some(out) = out {
                write_csv_with(&out, &params, &states, Some(&refs))?;
            }
            Ok(())
        }
        Command::Scenarios {
            task,
            n,
            seed,
            initial,
        } => {
            let mut base = Params::for_task(task.task());
            base.scenario.initial_actuator = initial.actuator();
            let ranges = Randomization::for_task(task.task());
            ranges.validate_against(&base)?;
            let mut set =
                vec![serde_json::json!({"name": "nominal", "randomized": false, "params": base})];
            for i in 0..n {
                let p = ranges.draw(&base, &mut env_core::rng::env_rng(seed, i as u64));
                set.push(serde_json::json!({"name": format!("random-{i:03}"), "randomized": true, "params": p}));
            }
            let doc = serde_json::json!({
                "description": format!("nominal plant + {n} plants from Randomization::nominal(), seed {seed}"),
                "scenarios": set,
            });
            println!(
                "{}",
                serde_json::to_string(&doc).expect("scenarios serialise")
            );
            Ok(())
        }
        Command::Compare {
            task,
            n,
            seed,
            initial,
            json,
        } => {
            use baselines::evaluation::{markdown_table, run_baseline, Report};
            let mut nominal = EnvConfig::for_task(task.task());
            nominal.params.scenario.initial_actuator = initial.actuator();
            nominal.threads = 0;
            let mut randomized = nominal.clone();
            randomized.randomization = Randomization::for_task(task.task());
            let mut all = Vec::new();
            for (title, cfg, count) in [
                ("nominal plant", &nominal, 1),
                ("randomised plants", &randomized, n),
            ] {
                let mut reports = Vec::new();
                for &name in baselines::BASELINES {
                    let episodes = run_baseline(cfg.clone(), name, count, seed)?;
                    reports.push((name, Report::of(&episodes)));
                }
                println!("### {title}\n\n{}", markdown_table(&reports));
                all.push((title, reports));
            }
            if let Some(path) = json {
                let text = serde_json::to_string_pretty(&all).expect("reports serialise");
                std::fs::write(&path, text).map_err(|source| Error::Io {
                    path: path.display().to_string(),
                    source,
                })?;
            }
            Ok(())
        }
    }
}

impl InitialArg {
    fn actuator(self) -> InitialActuator {
        match self {
            InitialArg::Closed => InitialActuator::Closed,
            InitialArg::Open => InitialActuator::Open,
            InitialArg::KissPoint => InitialActuator::KissPoint,
        }
    }
}

/// One engagement: its summary, the states and the clamp-load references of each period.
type Engagement = (EpisodeSummary, Vec<PlantState>, Vec<Option<f64>>);

/// Runs one engagement with the residual baseline and zero action.
fn engage(config: EnvConfig, seed: u64) -> Result<Engagement, Error> {
    let mut env = baselines::make_env(config, 1, seed)?;
    let mut states = vec![env.batch().state(0)];
    let mut refs = vec![None];
    loop {
        env.step(&[0.0])?;
        states.push(env.batch().state(0));
        refs.push(env.clamp_load_refs().next().flatten());
        if let Some(summary) = env.summaries().next().flatten() {
            return Ok((*summary, states, refs));
        }
    }
}

fn write_csv(out: &str, params: &Params, states: &[PlantState]) -> Result<(), Error> {
    write_csv_with(out, params, states, None)
}

fn write_csv_with(
    out: &str,
    params: &Params,
    states: &[PlantState],
    refs: Option<&[Option<f64>]>,
) -> Result<(), Error> {
    let names: Vec<&str> = columns(params).collect();
    let index: Vec<usize> = names
        .iter()
        .map(|c| PlantState::index_of(c).expect("CSV column is a state variable"))
        .collect();
    let mut text = names.join(",");
    if refs.is_some() {
        text.push_str(",n_cd");
    }
    text.push('\n');
    for (j, s) in states.iter().enumerate() {
        let mut values = vec![0.0; PlantState::LEN];
        s.write(|k, v| values[k] = v);
        let mut row: Vec<String> = index
            .iter()
            .map(|&k| format!("{:.9e}", values[k]))
            .collect();
        if let Some(r) = refs {
            row.push(r[j].map_or(String::new(), |v| format!("{v:.9e}")));
        }
        text.push_str(&row.join(","));
        text.push('\n');
    }
    let io = |source| Error::Io {
        path: out.to_string(),
        source,
    };
    if out == "-" {
        std::io::stdout().write_all(text.as_bytes()).map_err(io)
    } else {
        std::fs::write(out, text).map_err(io)
    }
}
