//! Arguments, parsed with clap.

use super::commands;
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

/// Active constrained layer damping of beams: optimal control voltage, loss factor,
/// kinetic energy and radiated sound power.
#[derive(Parser, Debug)]
#[command(name = "acld", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// No progress bars and no notes on stderr (errors and warnings still).
    #[arg(long, short, global = true)]
    quiet: bool,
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
        /// Also the damped modes of the passive treatment: frequency, modal loss
        /// factor (complex eigenvalue) and the modal-strain-energy estimate.
        #[arg(long)]
        damped: bool,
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
        /// Backend of the `max` strategy: eigen (the default), newton, dual (the default
        /// with voltage limits), clarabel or paper; a build has those its cargo features
        /// give (`iterative`: newton, `multi`: dual and clarabel).
        #[arg(long, value_name = "NAME")]
        solver: Option<String>,
        /// Skip the radiated sound power.
        #[arg(long)]
        no_sound_power: bool,
        #[command(flatten)]
        strategies: StrategyArgs,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Sweep every strategy over frequency and write a CSV (columns named with units).
    ///
    /// The range defaults to the scenario's [sweep] (1 to 1000 Hz at 0.5 Hz for the
    /// embedded ones). A strategy that fails at a frequency leaves its cells empty and
    /// names the reason in its status column; NaN and infinity are never written.
    /// Rows are written as they are computed (memory bounded whatever the count).
    Sweep {
        #[command(flatten)]
        model: ModelArgs,
        #[command(flatten)]
        range: RangeArgs,
        /// Backend of the `max` strategy: eigen (the default), newton, dual (the default
        /// with voltage limits), clarabel or paper; a build has those its cargo features
        /// give (`iterative`: newton, `multi`: dual and clarabel).
        #[arg(long, value_name = "NAME")]
        solver: Option<String>,
        /// Skip the radiated sound power (its columns are left out).
        #[arg(long)]
        no_sound_power: bool,
        #[command(flatten)]
        strategies: StrategyArgs,
        #[command(flatten)]
        output: OutputArgs,
    },
    /// Frequency response at xi: displacement per volt on patch 1 and per pascal.
    ///
    /// Per volt: 1 V on patch 1, no external load. Per pascal: the scenario's uniform
    /// pressure alone, divided by its amplitude. Magnitude and phase, as CSV or JSON.
    Frf {
        #[command(flatten)]
        model: ModelArgs,
        /// Position xi = x/a of the displacement (Fig. 5: the tip, xi = 1); a warning
        /// says when it is a support (where w = 0).
        #[arg(long = "at", value_name = "XI", allow_negative_numbers = true)]
        at: f64,
        #[command(flatten)]
        range: RangeArgs,
        #[command(flatten)]
        output: OutputArgs,
    },
    /// Study one scenario: the sweep, the figures and the report of `reproduce`, for
    /// any beam and any patch layout.
    ///
    /// Writes into DIR: sweep.csv; the control voltage and field of each patch;
    /// loss factor, kinetic energy and sound power per strategy; the paper's rule
    /// against the maximum (one patch without limits only: the rule has no answer
    /// otherwise, and the figures show the other strategies); the minimum-KE and
    /// minimum-power strategies with their 1/3-octave bands; summary.json and
    /// report.md with the damped modes and the mode-band table. The range defaults
    /// to the scenario's [sweep]. Files are written whole; others in DIR are left alone.
    Study {
        #[command(flatten)]
        model: ModelArgs,
        #[command(flatten)]
        range: RangeArgs,
        /// Output directory.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Leave out the minimum-KE and minimum-power strategies and their figures.
        #[arg(long)]
        no_strategies: bool,
        /// Leave out the sections after the standard report (temperature,
        /// sensitivity, best layouts).
        #[arg(long)]
        no_sections: bool,
    },
    /// Sensitivity of the natural frequencies, loss factors, |V| and kinetic energy to
    /// every scalar input (d ln y / d ln p and the change over a +- range), or, with
    /// --slide, f1 and f2 as the patch slides along the beam.
    Sensitivity(super::sensitivity::SensitivityArgs),
    /// Design the patch layout: where to put 1 to 8 patches and how long to make
    /// them (total coverage fixed or within bounds, minimum length and gap), so that a
    /// band-averaged response under each patch's own voltage limit is smallest.
    /// Global search (particle swarm, repeatable with --seed) and a local
    /// polish; writes a scenario TOML and FILE.svg beside it, only when it succeeds.
    #[cfg(feature = "design")]
    Optimize(super::optimize::OptimizeArgs),
    /// Viscoelastic material data: fit a modulus model to measured data, show a modulus.
    Material {
        #[command(subcommand)]
        action: MaterialAction,
    },
    /// Reproduce the paper's Figs. 5-18: sweeps, SVG figures, summary.json, report.md.
    ///
    /// Runs the four embedded scenarios (validation, paper-ss, paper-clamped,
    /// paper-cantilever) from 1 to 1000 Hz at 0.5 Hz. DIR is created if missing; if it
    /// exists, the files this command writes are replaced (each written whole: a
    /// temporary file in the same directory, then a rename) and every other file in it
    /// is left alone.
    Reproduce {
        /// Output directory.
        #[arg(long, value_name = "DIR", default_value = "out")]
        out: PathBuf,
        /// Frequency step (Hz); the paper's figures use 0.5 Hz.
        #[arg(long, value_name = "HZ", default_value_t = 0.5)]
        step: f64,
        /// Leave out the strategy comparison (minimum KE and sound power against the
        /// maximum loss factor: figures, 1/3-octave tables, strategies.json).
        #[arg(long)]
        no_strategies: bool,
        /// Temperature of every viscoelastic layer (C). The embedded scenarios' Eq. 24
        /// modulus has no shift law, so their sweeps do not change; the temperature
        /// section (a WLF-shifted modulus) adds it to its temperatures.
        #[arg(long, value_name = "C", allow_negative_numbers = true)]
        temperature: Option<f64>,
        /// Leave out the sections after the standard report (temperature,
        /// sensitivity, best layouts).
        #[arg(long)]
        no_sections: bool,
    },
    /// Feedback control: every patch gets V = -(KP y + KD dy/dt) from one sensor.
    ///
    /// Poles, margins and closed-loop modes come from the time-domain (GHM)
    /// realization; `at` (--freq) and the sweep from the scenario's own modulus.
    #[cfg(feature = "control")]
    Control(super::control::ControlArgs),
    /// Time response of the feedback loop to an impulse, a step or a tone burst of the
    /// load, with voltage saturation (--max-voltage): a CSV and a figure beside it.
    #[cfg(feature = "control")]
    Simulate(super::simulate::SimulateArgs),
    /// Tune PD gains per patch (band-averaged KE or sound power, or the smallest
    /// closed-loop loss factor) under stability, margin and voltage limits; writes the
    /// scenario with its `[control]` table.
    #[cfg(feature = "control")]
    Tune(super::tune::TuneArgs),
    /// Fit a stable proper rational controller H(s) to the sensor-to-voltage transfer
    /// function of an open-loop strategy (V = -H y); writes the scenario with its
    /// `[[control.rational]]` and compares the closed loop with the ideal.
    #[cfg(feature = "control")]
    FitController(super::fit_controller::FitControllerArgs),
}

/// A frequency range; each bound defaults to the scenario's [sweep].
#[derive(Args, Debug, Clone)]
pub struct RangeArgs {
    /// First frequency (Hz) [default: the scenario's sweep.from_hz; 1 for the
    /// embedded scenarios].
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    pub from: Option<f64>,
    /// Last frequency (Hz): included with --points, and with --step when the steps
    /// land on it (otherwise the last step below it, and a note says so) [default:
    /// the scenario's sweep.to_hz; 1000 for the embedded].
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    pub to: Option<f64>,
    /// Step (Hz) [default: the scenario's sweep.step_hz; 0.5 for the embedded].
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    pub step: Option<f64>,
    /// Number of frequencies from --from to --to, both included, instead of --step
    /// [default: the scenario's sweep.points, if any].
    #[arg(long, value_name = "N", conflicts_with = "step")]
    pub points: Option<usize>,
    /// Space the --points logarithmically [default: the scenario's sweep.log].
    #[arg(long)]
    pub log: bool,
}

/// Where and how a table is written.
#[derive(Args, Debug, Clone)]
pub struct OutputArgs {
    /// Output file, or `-` for standard output. A regular file is replaced whole
    /// (a temporary file beside it, then a rename; a failed run leaves it as it
    /// was); a device, FIFO or a symbolic link's target is written in place.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// csv (columns named with units) or json (an array of objects, one per
    /// frequency: the CSV's quantities as keys; a sweep's rows hold `freq_hz`,
    /// `strategies`, `bare` and `estimated_error`, as in `eval --json`).
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    pub format: Format,
}

/// A table's file format.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Comma-separated values, one row per frequency.
    Csv,
    /// A JSON array, one object per frequency.
    Json,
}

/// Which strategies to compute besides passive, the paper's rule and the maximum.
#[derive(Args, Debug, Clone)]
pub struct StrategyArgs {
    /// Comma list of strategies: passive, paper, max (always computed), min-ke
    /// (minimum host kinetic energy), min-power (minimum sound power), min-disp
    /// (minimum |w| at --at), each under the same voltage limits as max.
    #[arg(long, value_name = "LIST", default_value = "passive,paper,max")]
    pub strategies: String,
    /// Position xi = x/a of the displacement minimized by min-disp (only with min-disp).
    #[arg(long = "at", value_name = "XI", allow_negative_numbers = true)]
    pub at: Option<f64>,
}

#[derive(Subcommand, Debug)]
enum MaterialAction {
    /// Fit `fractional` or `ghm:N` to a CSV (freq_hz,storage_pa,loss_factor
    /// [,temperature_c]) by least squares on ln G' and ln eta; writes [modulus]
    /// (nothing is written if the fit fails).
    #[cfg(feature = "material")]
    Fit {
        /// The measured data (CSV with a header line).
        data: PathBuf,
        /// `fractional` or `ghm:N` (N mini-oscillators, 1 to 8).
        #[arg(long)]
        model: String,
        /// The data has a temperature_c column: reduce it to one master curve with
        /// --wlf or --arrhenius (kept in the fitted modulus).
        #[arg(long)]
        temperature_column: bool,
        /// WLF shift law: C1,C2,T_REF_C.
        #[arg(long, value_name = "C1,C2,T_REF_C", allow_negative_numbers = true)]
        wlf: Option<String>,
        /// Arrhenius shift law: EA_J_MOL,T_REF_C.
        #[arg(long, value_name = "EA,T_REF_C", allow_negative_numbers = true)]
        arrhenius: Option<String>,
        /// Output material TOML (written whole: temporary file, then rename).
        #[arg(long, value_name = "FILE.toml")]
        out: PathBuf,
    },
    /// The modulus of a material file at a point (--freq [--temperature]), or the
    /// figure of G' and the loss factor over reduced frequency with the fit's data.
    Show {
        /// A material TOML with a [modulus] table.
        file: PathBuf,
        /// Frequency (Hz).
        #[arg(long = "freq", value_name = "HZ", allow_negative_numbers = true)]
        freq_hz: Option<f64>,
        /// Temperature (C), with --freq.
        #[arg(long, value_name = "C", allow_negative_numbers = true)]
        temperature: Option<f64>,
        /// Print JSON (with --freq).
        #[arg(long)]
        json: bool,
        /// The figure's SVG file (default: FILE.svg).
        #[arg(long, value_name = "FILE.svg")]
        out: Option<PathBuf>,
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
    /// An embedded scenario name (see `acld scenarios`), or else a path to a TOML
    /// file. An embedded name wins over a file of the same name: write `./NAME` for
    /// the file. Which one was loaded is said on stderr.
    pub scenario: String,
    /// Flexural mode count N5 (overrides the scenario; selects the assumed modes
    /// unless --discretization says otherwise).
    #[arg(long, value_name = "N")]
    pub modes_flexural: Option<usize>,
    /// Longitudinal mode count N3 per patch (overrides the scenario; selects the
    /// assumed modes unless --discretization says otherwise).
    #[arg(long, value_name = "N")]
    pub modes_longitudinal: Option<usize>,
    /// Replace the patches by copies of the first at these extents in xi, e.g. "0.05-0.25,0.55-0.75".
    #[arg(long, value_name = "LIST")]
    pub patches: Option<String>,
    /// One voltage-amplitude limit for every patch (V).
    #[arg(long, value_name = "V", allow_negative_numbers = true)]
    pub max_voltage: Option<f64>,
    /// Temperature of every viscoelastic layer (C; overrides the scenario's); it moves
    /// moduli with a `wlf` or `arrhenius` shift. `acld sweep` also takes FROM:TO:STEP:
    /// the map over frequency and temperature.
    #[arg(long, value_name = "C", allow_negative_numbers = true)]
    pub temperature: Option<String>,
    /// The discretization of the energies (overrides the scenario's
    /// [discretization] method): elements (finite elements, --elements per beam
    /// length; the default) or modes (the paper's assumed modes, counts from [modes]
    /// or --modes-*; also chosen by a [modes] table or a --modes-* flag).
    #[arg(long, value_enum, value_name = "METHOD")]
    pub discretization: Option<DiscretizationArg>,
    /// Elements per beam length with the elements (overrides the scenario's
    /// discretization.elements; kept at every frequency). Without it each frequency
    /// takes the smallest of 2, 3, 4, 6 and 10 that resolves it (10 above); `modes`
    /// and the state-space commands use 10.
    #[arg(long, value_name = "N")]
    pub elements: Option<usize>,
    /// Element order with the elements, the degree of w (overrides the scenario's
    /// discretization.order; 3 to 8) [default: 8].
    #[arg(long = "element-order", id = "element_order", value_name = "P")]
    pub order: Option<usize>,
    /// Pick the sizes (mode counts or elements) so that the estimated relative error of
    /// the loss factors and voltages stays below TOL over the command's frequencies
    /// (from 1e-8 to 0.1); instead of --modes-* and --elements.
    #[arg(long, value_name = "TOL", allow_negative_numbers = true)]
    pub accuracy: Option<f64>,
    /// Kinematics of the host's axial displacement (overrides the scenario's
    /// beam.kinematics): paper (u_b = -c1 u_c on each patch, the default) or
    /// layerwise (its own field over the whole beam; docs/model.md section 14).
    #[arg(long, value_name = "NAME")]
    pub kinematics: Option<String>,
}

/// `--discretization`.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiscretizationArg {
    /// The paper's assumed modes.
    Modes,
    /// Finite elements.
    Elements,
}

/// Parses the command line and runs the command.
pub fn run() -> Result<(), String> {
    let cli = Cli::parse();
    let quiet = cli.quiet;
    commands::set_quiet(quiet);
    match cli.command {
        Command::Scenarios => commands::scenarios(),
        Command::Scenario {
            action: ScenarioAction::Show { name },
        } => commands::scenario_show(&name),
        Command::Modes {
            model,
            count,
            damped,
            json,
        } => commands::modes(&model, count, damped, json),
        Command::Eval {
            model,
            freq_hz,
            solver,
            no_sound_power,
            strategies,
            json,
        } => commands::eval(&model, freq_hz, solver, !no_sound_power, &strategies, json),
        Command::Sweep {
            model,
            range,
            solver,
            no_sound_power,
            strategies,
            output,
        } => commands::sweep(
            &model,
            &range,
            solver,
            !no_sound_power,
            &strategies,
            &output,
        ),
        Command::Frf {
            model,
            at,
            range,
            output,
        } => commands::frf(&model, at, &range, &output),
        Command::Study {
            model,
            range,
            out,
            no_strategies,
            no_sections,
        } => commands::study(&model, &range, &out, !no_strategies, !no_sections),
        Command::Sensitivity(a) => super::sensitivity::run(&a),
        #[cfg(feature = "design")]
        Command::Optimize(args) => super::optimize::run(&args),
        #[cfg(feature = "material")]
        Command::Material {
            action:
                MaterialAction::Fit {
                    data,
                    model,
                    temperature_column,
                    wlf,
                    arrhenius,
                    out,
                },
        } => {
            let shift = super::material::shift_from_flags(wlf.as_deref(), arrhenius.as_deref())?;
            super::material::fit(&data, &model, temperature_column, shift, &out)
        }
        Command::Material {
            action:
                MaterialAction::Show {
                    file,
                    freq_hz,
                    temperature,
                    json,
                    out,
                },
        } => super::material::show(&file, freq_hz, temperature, json, out),
        Command::Reproduce {
            out,
            step,
            no_strategies,
            temperature,
            no_sections,
        } => commands::reproduce(
            &out,
            step,
            !no_strategies,
            !quiet,
            temperature,
            !no_sections,
        ),
        #[cfg(feature = "control")]
        Command::Control(args) => super::control::run(&args),
        #[cfg(feature = "control")]
        Command::Simulate(args) => super::simulate::run(&args),
        #[cfg(feature = "control")]
        Command::Tune(args) => super::tune::run(&args),
        #[cfg(feature = "control")]
        Command::FitController(args) => super::fit_controller::run(&args),
    }
}
