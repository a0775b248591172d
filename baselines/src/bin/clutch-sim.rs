//! `clutch-sim`: command line of the clutch simulator.
//!
//! Errors print one line on stderr and exit with code 2.
#![allow(rustdoc::broken_intra_doc_links)] // the doc comments are clap's --help text, not rustdoc

use clap::{Parser, Subcommand, ValueEnum};
use env_core::params::{Format, InitialActuator, Task};
use env_core::profile::{
    open_loop_periods, run_open_loop, CsvPoints, CurrentProfile, StreamingProfile,
};
use env_core::{
    ActionMode, AutoReset, EnvConfig, EpisodeSummary, Error, Params, PlantState, Randomization,
};
use std::io::{BufRead, BufReader, BufWriter, Write};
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
        #[arg(long, default_value_t = 1e-3, allow_negative_numbers = true)]
        period: f64,
        /// Duration [s]; defaults to the profile's last sample time.
        #[arg(long, allow_negative_numbers = true)]
        duration: Option<f64>,
        /// Output CSV file; `-` writes to stdout.
        #[arg(long, default_value = "-")]
        out: String,
    },
    /// Run one engagement with a baseline controller; print its metrics as JSON and write the
    /// trajectory (the open-loop columns plus `n_cd` [N], the clamp-load reference, empty
    /// where the controller has none).
    Engage {
        /// Baseline controller (the names of `baselines::BASELINES`).
        #[arg(long, default_value = "backstepping",
              value_parser = clap::builder::PossibleValuesParser::new(baselines::BASELINES))]
        controller: String,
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
        #[arg(long, value_parser = task_arg)]
        task: Option<Task>,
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
        #[arg(long, value_parser = task_arg, default_value = "engagement")]
        task: Task,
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
        #[arg(long, value_parser = task_arg, default_value = "engagement")]
        task: Task,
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

/// A task by its name (`upshift`, …: [`Task::preset`] declares them); the error lists the
/// valid names.
fn task_arg(name: &str) -> Result<Task, String> {
    env_core::names::parse_name("task", name).map_err(|e| e.to_string())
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
    let Some(path) = path else {
        return Ok(Params::default());
    };
    let format = Format::from_path(path)?;
    Params::from_str_as(&read_text(path)?, format).map_err(|e| match e {
        Error::Parse { message, .. } => Error::Parse {
            what: path.display().to_string(),
            message,
        },
        other => other,
    })
}

/// The text of an input file, without a UTF-8 byte-order mark.
fn read_text(path: &std::path::Path) -> Result<String, Error> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.display().to_string(),
        source,
    })?;
    Ok(match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_string(),
        None => text,
    })
}

/// An input file, buffered, to read line by line.
fn open_text(path: &str) -> Result<impl BufRead, Error> {
    let f = std::fs::File::open(path).map_err(|source| Error::Io {
        path: path.to_string(),
        source,
    })?;
    Ok(BufReader::new(f))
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
            if env_core::profile::BUILTIN_PROFILES.contains(&profile.as_str()) {
                let profile = CurrentProfile::builtin(&profile)?;
                let duration = duration.unwrap_or(profile.duration());
                open_loop_periods(period, duration)?; // before the output file is created
                let mut csv = CsvOut::create(&out, &p, false)?;
                run_open_loop(
                    p,
                    period,
                    duration,
                    |t| Ok(profile.eval(t)),
                    |s| csv.row(s, None),
                )?;
                csv.finish()?;
            } else {
                // Two passes over the file, each line by line (constant memory): the first
                // checks every sample and finds the last time before any output.
                let bad = |e: Error| Error::input(profile.clone(), e.to_string());
                let mut last = None;
                for point in CsvPoints::new(open_text(&profile)?) {
                    last = Some(point.map_err(bad)?.0);
                }
                let last =
                    last.ok_or_else(|| Error::input(profile.clone(), "needs at least one sample"))?;
                let duration = duration.unwrap_or(last);
                open_loop_periods(period, duration)?;
                let mut points =
                    StreamingProfile::new(CsvPoints::new(open_text(&profile)?)).map_err(bad)?;
                let mut csv = CsvOut::create(&out, &p, false)?;
                run_open_loop(
                    p,
                    period,
                    duration,
                    |t| points.eval(t).map_err(bad),
                    |s| csv.row(s, None),
                )?;
                csv.finish()?;
            }
            Ok(())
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
            let task_name = task.map(|t| t.name());
            let mut cfg = match &config {
                Some(path) => {
                    let text = read_text(path)?;
                    let bad = |e: Error| Error::input(path.display().to_string(), e.to_string());
                    let mut value: serde_json::Value = serde_json::from_str(&text)
                        .map_err(|e| Error::input(path.display().to_string(), e.to_string()))?;
                    if let (Some(name), Some(obj)) = (&task_name, value.as_object_mut()) {
                        obj.insert("task".into(), name.clone().into());
                    }
                    EnvConfig::from_json(&value.to_string()).map_err(bad)?
                }
                None => EnvConfig::for_task(task.unwrap_or_default()),
            };
            if params.is_some() {
                cfg.params = load_params(params.as_ref())?;
            }
            cfg.params.scenario.initial_actuator = initial.actuator();
            if randomize {
                cfg.randomization = Randomization::for_task(cfg.task);
            }
            cfg.action_mode = ActionMode::Residual;
            cfg.residual_controller = controller;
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
            let mut base = Params::for_task(task);
            base.scenario.initial_actuator = initial.actuator();
            let ranges = Randomization::for_task(task);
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
            let mut nominal = EnvConfig::for_task(task);
            nominal.params.scenario.initial_actuator = initial.actuator();
            nominal.threads = 0;
            let mut randomized = nominal.clone();
            randomized.randomization = Randomization::for_task(task);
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

fn write_csv_with(
    out: &str,
    params: &Params,
    states: &[PlantState],
    refs: Option<&[Option<f64>]>,
) -> Result<(), Error> {
    let mut csv = CsvOut::create(out, params, refs.is_some())?;
    for (j, s) in states.iter().enumerate() {
        csv.row(s, refs.map(|r| r[j]))?;
    }
    csv.finish()
}

/// The trajectory CSV, written row by row through a buffer (constant memory).
struct CsvOut {
    out: String,
    sink: BufWriter<Box<dyn Write>>,
    index: Vec<usize>,
    values: Vec<f64>,
}

impl CsvOut {
    /// Creates `out` (`-`: stdout) and writes the header (plus `n_cd` with `refs`).
    fn create(out: &str, params: &Params, refs: bool) -> Result<Self, Error> {
        let sink: Box<dyn Write> = if out == "-" {
            Box::new(std::io::stdout())
        } else {
            Box::new(std::fs::File::create(out).map_err(|source| Error::Io {
                path: out.to_string(),
                source,
            })?)
        };
        let names: Vec<&str> = columns(params).collect();
        let index = names
            .iter()
            .map(|c| PlantState::index_of(c).expect("CSV column is a state variable"))
            .collect();
        let mut csv = Self {
            out: out.to_string(),
            sink: BufWriter::with_capacity(1 << 16, sink),
            index,
            values: vec![0.0; PlantState::LEN],
        };
        let header = names.join(",") + if refs { ",n_cd\n" } else { "\n" };
        csv.write(header.as_bytes())?;
        Ok(csv)
    }

    fn write(&mut self, bytes: &[u8]) -> Result<(), Error> {
        self.sink.write_all(bytes).map_err(|source| Error::Io {
            path: self.out.clone(),
            source,
        })
    }

    /// One row: the state's columns, then the reference (empty where `None`) if given.
    fn row(&mut self, s: &PlantState, reference: Option<Option<f64>>) -> Result<(), Error> {
        let values = &mut self.values;
        s.write(|k, v| values[k] = v);
        let mut line = String::with_capacity(16 * (self.index.len() + 1));
        for (j, &k) in self.index.iter().enumerate() {
            if j > 0 {
                line.push(',');
            }
            line.push_str(&format!("{:.9e}", self.values[k]));
        }
        if let Some(r) = reference {
            line.push(',');
            if let Some(v) = r {
                line.push_str(&format!("{v:.9e}"));
            }
        }
        line.push('\n');
        self.write(line.as_bytes())
    }

    fn finish(mut self) -> Result<(), Error> {
        self.sink.flush().map_err(|source| Error::Io {
            path: self.out.clone(),
            source,
        })
    }
}
