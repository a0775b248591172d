//! `clutch-sim`: command line of the clutch simulator.
//!
//! Errors print one line on stderr and exit with code 2.

use clap::{Parser, Subcommand, ValueEnum};
use env_core::params::{Format, InitialActuator};
use env_core::profile::{simulate_open_loop, CurrentProfile};
use env_core::{Error, Params, PlantState};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// Simulator of an electrohydraulically actuated dry clutch (see MODEL.md).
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

/// Columns of the open-loop CSV, MODEL.md symbols.
const COLUMNS: &[&str] = &[
    "t", "i_c", "f_m", "x_v", "v_v", "q_1", "p_1", "q_2", "p_2", "x_c1", "v_c1", "f_b", "x_c2",
    "v_c2", "n_c", "mu", "T_c", "omega_e", "omega_c2", "omega_g", "omega_w", "theta_cg",
    "theta_gw",
];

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
            p.scenario.initial_actuator = match initial {
                InitialArg::Closed => InitialActuator::Closed,
                InitialArg::Open => InitialActuator::Open,
                InitialArg::KissPoint => InitialActuator::KissPoint,
            };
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
            let states = simulate_open_loop(p, &profile, period, duration)?;
            write_csv(&out, &states)
        }
    }
}

fn write_csv(out: &str, states: &[PlantState]) -> Result<(), Error> {
    let index: Vec<usize> = COLUMNS
        .iter()
        .map(|c| PlantState::index_of(c).expect("CSV column is a state variable"))
        .collect();
    let mut text = COLUMNS.join(",");
    text.push('\n');
    for s in states {
        let mut values = vec![0.0; PlantState::LEN];
        s.write(|k, v| values[k] = v);
        let row: Vec<String> = index
            .iter()
            .map(|&k| format!("{:.9e}", values[k]))
            .collect();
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
