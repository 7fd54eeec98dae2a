//! `acld sensitivity`: which inputs move the answers (issue 20), and the patch-slide
//! study of the validation cantilever.

use super::commands::load_scenario;
use acld::core::error::readable;
use acld::sensitivity::{self as sens, At, Options, Quantity};
use clap::Args;
use std::path::{Path, PathBuf};

/// Arguments of `acld sensitivity`.
#[derive(Args, Debug)]
pub struct SensitivityArgs {
    /// An embedded scenario name or a TOML file.
    scenario: String,
    /// Frequency (Hz) of the loss factors, |V| and kinetic energy.
    #[arg(
        long = "freq",
        value_name = "HZ",
        allow_negative_numbers = true,
        conflicts_with = "band"
    )]
    freq_hz: Option<f64>,
    /// A band "FROM-TO" in Hz: the mean over --points equally spaced frequencies.
    #[arg(long, value_name = "FROM-TO")]
    band: Option<String>,
    /// Frequencies in the --band.
    #[arg(long, value_name = "N", default_value_t = 21)]
    points: usize,
    /// Comma-separated quantities: f1_hz..f48_hz, eta_passive, eta_max, v_max_abs
    /// (v_max_abs_K for patch K), ke_passive_db, sound_power_passive_db (default: f1-f3
    /// and all the others).
    #[arg(long = "of", value_name = "QUANTITIES")]
    of: Option<String>,
    /// The +- range of relative inputs, in percent.
    #[arg(
        long,
        value_name = "PERCENT",
        default_value_t = 10.0,
        allow_negative_numbers = true
    )]
    range_percent: f64,
    /// The +- range of patch positions, in mm.
    #[arg(
        long,
        value_name = "MM",
        default_value_t = 1.0,
        allow_negative_numbers = true
    )]
    range_mm: f64,
    /// Relative step of the central differences.
    #[arg(long, value_name = "H", default_value_t = sens::DEFAULT_STEP, allow_negative_numbers = true)]
    step: f64,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Write a tornado SVG per quantity (and, with --slide, slide.csv and slide.svg)
    /// to this directory (created if missing).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Instead: slide the first patch (length kept) along the beam and print f1, f2
    /// against its start as CSV (start from 0 in steps of --slide-step).
    #[arg(long)]
    slide: bool,
    /// Step of the patch start in the --slide study (xi).
    #[arg(long, value_name = "XI", default_value_t = 0.01, requires = "slide")]
    slide_step: f64,
    /// Temperature of every viscoelastic layer (C; overrides the scenario's); it moves
    /// moduli with a `wlf` or `arrhenius` shift.
    #[arg(long, value_name = "C", allow_negative_numbers = true)]
    temperature: Option<f64>,
}

fn parse_band(band: &str) -> Result<(f64, f64), String> {
    let bad = || format!("invalid input: `--band` = {band}; allowed: FROM-TO in Hz, e.g. 20-500");
    let (a, b) = band.split_once('-').ok_or_else(bad)?;
    Ok((
        a.trim().parse().map_err(|_| bad())?,
        b.trim().parse().map_err(|_| bad())?,
    ))
}

fn write(path: &Path, text: &str) -> Result<(), String> {
    acld::sweep::write_atomic(path, text.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// A study's error, its options named by the flags that set them.
fn flag_error(e: sens::SensitivityError) -> String {
    match e {
        sens::SensitivityError::Option {
            option,
            value,
            allowed,
        } => {
            let flag = match option.as_str() {
                "step" => "--step",
                "band points" => "--points",
                "range" => "--range-percent (as a fraction)",
                "range_mm" => "--range-mm (in m)",
                other => other,
            };
            format!("invalid input: `{flag}` = {value}; allowed: {allowed}")
        }
        e => e.to_string(),
    }
}

/// The staging directory inside `--out` DIR: the figures go there and into DIR
/// only when all are written (see [`acld::output::StagedDir`]).
fn out_dir(dir: &Path) -> Result<acld::output::StagedDir, String> {
    let stage = acld::output::StagedDir::begin(dir)
        .map_err(|e| format!("cannot write into {} (--out): {e}", dir.display()))?;
    for n in stage.notes() {
        eprintln!("{n}");
    }
    Ok(stage)
}

/// Writes `files` (name, contents) into the staging directory, then moves them into DIR.
fn write_all(
    stage: acld::output::StagedDir,
    dir: &Path,
    files: &[(String, String)],
) -> Result<(), String> {
    let mut written = Vec::with_capacity(files.len());
    for (name, text) in files {
        let p = stage.path().join(name);
        write(&p, text).map_err(|e| stage.final_text(&e))?;
        written.push(p);
    }
    stage
        .commit(&written)
        .map(|_| ())
        .map_err(|e| format!("cannot write into {} (--out): {e}", dir.display()))
}

/// Runs `acld sensitivity`.
pub fn run(a: &SensitivityArgs) -> Result<(), String> {
    let mut scenario = load_scenario(&a.scenario)?;
    if let Some(t) = a.temperature {
        acld::core::temperature::check_temperature("--temperature", t)
            .map_err(|e| e.to_string())?;
        scenario = scenario.with_temperature(t);
        super::commands::warn_if_no_shift(&scenario);
        // The shift law's own limits (the WLF pole), named by the flag.
        acld::core::Layout::new(scenario.clone())
            .map_err(|e| format!("at --temperature {}: {e}", readable(t)))?;
    }
    if a.slide {
        if !(a.slide_step > 0.0 && a.slide_step <= 0.5) {
            return Err(format!(
                "invalid input: `--slide-step` = {}; allowed: 0 < XI <= 0.5",
                readable(a.slide_step)
            ));
        }
        let p = scenario
            .patches
            .first()
            .ok_or("--slide: the scenario has no [[patch]] to slide")?;
        let length = p.end - p.start;
        let count = ((1.0 - length) / a.slide_step + 1e-9).floor() as usize;
        let starts: Vec<f64> = (0..=count)
            .map(|i| (i as f64 * a.slide_step * 1e9).round() / 1e9)
            .collect();
        let stage = a.out.as_deref().map(out_dir).transpose()?;
        let rows = sens::slide(&scenario, &starts).map_err(|e| e.to_string())?;
        let csv = sens::text::slide_csv(&rows);
        match (&a.out, stage) {
            (Some(dir), Some(stage)) => {
                let paper = (scenario.name == "validation").then_some((25.25, 151.0));
                let title = format!(
                    "{}: f1, f2 as the patch (length {}) slides along the beam",
                    scenario.name,
                    acld_report::plots::tick(length)
                );
                let svg = sens::figures::slide(&rows, &title, paper)?;
                write_all(
                    stage,
                    dir,
                    &[("slide.csv".into(), csv), ("slide.svg".into(), svg)],
                )?;
                eprintln!("wrote {0}/slide.csv and {0}/slide.svg", dir.display());
            }
            _ => print!("{csv}"),
        }
        return Ok(());
    }
    let at = match (a.freq_hz, &a.band) {
        (Some(f), None) => At::Freq { freq_hz: f },
        (None, Some(b)) => {
            let (from_hz, to_hz) = parse_band(b)?;
            At::Band {
                from_hz,
                to_hz,
                points: a.points,
            }
        }
        _ => return Err("give --freq HZ or --band FROM-TO (or --slide)".into()),
    };
    let quantities: Vec<Quantity> = match &a.of {
        None => sens::default_quantities(&scenario),
        Some(list) => list
            .split(',')
            .map(|k| {
                Quantity::parse(k.trim()).ok_or_else(|| {
                    format!(
                        "--of: unknown quantity `{}`; allowed: f1_hz..f48_hz, eta_passive, eta_max, v_max_abs, v_max_abs_K, ke_passive_db, sound_power_passive_db",
                        k.trim()
                    )
                })
            })
            .collect::<Result<_, _>>()?,
    };
    if !(a.range_percent > 0.0 && a.range_percent < 100.0) {
        return Err(format!(
            "invalid input: `--range-percent` = {}; allowed: 0 < PERCENT < 100",
            readable(a.range_percent)
        ));
    }
    if !(a.range_mm > 0.0 && a.range_mm.is_finite()) {
        return Err(format!(
            "invalid input: `--range-mm` = {}; allowed: a finite length > 0 (mm)",
            readable(a.range_mm)
        ));
    }
    let options = Options {
        step: a.step,
        range: a.range_percent / 100.0,
        range_m: a.range_mm * 1e-3,
    };
    let stage = a.out.as_deref().map(out_dir).transpose()?;
    let study = sens::sensitivities(&scenario, &at, &quantities, &options).map_err(flag_error)?;
    if let (Some(dir), Some(stage)) = (&a.out, stage) {
        let mut files = Vec::with_capacity(study.quantities.len());
        for (i, q) in study.quantities.iter().enumerate() {
            let svg = sens::figures::tornado(&study, i, &scenario.name)?;
            files.push((format!("tornado_{}.svg", q.key), svg));
        }
        write_all(stage, dir, &files)?;
        eprintln!(
            "wrote {} to {}",
            super::commands::plural(study.quantities.len(), "tornado figure"),
            dir.display()
        );
    }
    if a.json {
        let text =
            serde_json::to_string_pretty(&sens::text::json(&study)).map_err(|e| e.to_string())?;
        println!("{text}");
    } else {
        print!("{}", sens::text::table(&study));
    }
    Ok(())
}
