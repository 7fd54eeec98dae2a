//! Arguments, parsed with clap.

use super::commands;
use clap::{Args, Parser, Subcommand};

/// Active constrained layer damping of beams: optimal control voltage, loss factor,
/// kinetic energy and radiated sound power.
#[derive(Parser, Debug)]
#[command(name = "acld", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// List the embedded scenarios.
    Scenarios,
    /// Show an embedded scenario as TOML (copy, edit, pass the file back as SCENARIO).
    Scenario {
        #[command(subcommand)]
        action: ScenarioAction,
    },
    /// Natural frequencies (self-consistent with the frequency-dependent modulus).
    Modes {
        #[command(flatten)]
        model: ModelArgs,
        /// How many flexural modes.
        #[arg(long, default_value_t = 6)]
        count: usize,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Everything at one frequency: passive, the paper's rule, the maximum, the bare beam.
    Eval {
        #[command(flatten)]
        model: ModelArgs,
        /// Frequency (Hz).
        #[arg(long = "freq", value_name = "HZ", allow_negative_numbers = true)]
        freq_hz: f64,
        /// Backend of the `max` strategy (default: eigen; dual with voltage limits).
        #[arg(long)]
        solver: Option<String>,
        /// Skip the radiated sound power.
        #[arg(long)]
        no_sound_power: bool,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Subcommand, Debug)]
enum ScenarioAction {
    /// Print the scenario NAME as TOML.
    Show {
        /// An embedded scenario name (see `acld scenarios`) or a path to a TOML file.
        name: String,
    },
}

/// The scenario and what may override it.
#[derive(Args, Debug, Clone)]
pub struct ModelArgs {
    /// An embedded scenario name (see `acld scenarios`) or a path to a TOML file.
    pub scenario: String,
    /// Flexural mode count N5 (overrides the scenario).
    #[arg(long, value_name = "N")]
    pub modes_flexural: Option<usize>,
    /// Longitudinal mode count N3 per patch (overrides the scenario).
    #[arg(long, value_name = "N")]
    pub modes_longitudinal: Option<usize>,
    /// Replace the patches by copies of the first at these extents in xi, e.g. "0.05-0.25,0.55-0.75".
    #[arg(long, value_name = "LIST")]
    pub patches: Option<String>,
    /// One voltage-amplitude limit for every patch (V).
    #[arg(long, value_name = "V", allow_negative_numbers = true)]
    pub max_voltage: Option<f64>,
}

/// Parses the command line and runs the command.
pub fn run() -> Result<(), String> {
    let cli = Cli::parse();
    match cli.command {
        Command::Scenarios => commands::scenarios(),
        Command::Scenario {
            action: ScenarioAction::Show { name },
        } => commands::scenario_show(&name),
        Command::Modes { model, count, json } => commands::modes(&model, count, json),
        Command::Eval {
            model,
            freq_hz,
            solver,
            no_sound_power,
            json,
        } => commands::eval(&model, freq_hz, solver, !no_sound_power, json),
    }
}
