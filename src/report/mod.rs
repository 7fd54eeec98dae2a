//! `acld reproduce`: the four embedded scenarios swept over the paper's range, the
//! CSV data and SVG figures of Figs. 5 to 18, `summary.json` and `report.md`.
//!
//! Every file is written whole (a temporary file in the same directory, then a
//! rename); files already in the output directory are replaced, others are left alone.

pub mod compare;
pub mod markdown;
pub mod summary;

use crate::evaluate::{Evaluator, EvaluatorOptions};
use crate::plots::{self, Marker};
use crate::sweep::{self, write_atomic, FrfRow, Grid, Row};
use acld_core::{scenarios, Layout, Model};
use std::path::{Path, PathBuf};
use summary::{ScenarioSummary, Summary};

/// The validation scenario (Fig. 5).
pub const VALIDATION: &str = "validation";

/// The three beams of Figs. 6-18, with their figure numbers
/// (voltage, loss factor, kinetic energy, sound power) and a short name.
pub const BEAMS: [(&str, &str, [u32; 4]); 3] = [
    ("paper-ss", "simply supported", [6, 9, 13, 16]),
    ("paper-clamped", "clamped", [7, 10, 14, 17]),
    ("paper-cantilever", "cantilever", [8, 11, 15, 18]),
];

/// What to reproduce, and where.
#[derive(Clone, Debug)]
pub struct ReproduceOptions {
    /// Output directory (created if missing).
    pub out_dir: PathBuf,
    /// First frequency (Hz); the paper's 1 Hz.
    pub from_hz: f64,
    /// Last frequency (Hz); the paper's 1000 Hz.
    pub to_hz: f64,
    /// Step (Hz); 0.5 Hz by default, coarser for quick checks.
    pub step_hz: f64,
    /// Show a progress bar (only drawn when stderr is a terminal).
    pub progress: bool,
    /// Also compute the minimum-KE and minimum-sound-power strategies on the three
    /// beams and write their comparison (figures, `strategies.json`, a report section).
    pub strategies: bool,
}

impl Default for ReproduceOptions {
    fn default() -> Self {
        ReproduceOptions {
            out_dir: PathBuf::from("out"),
            from_hz: 1.0,
            to_hz: 1000.0,
            step_hz: 0.5,
            progress: false,
            strategies: false,
        }
    }
}

/// What [`reproduce`] wrote.
#[derive(Clone, Debug)]
pub struct Reproduced {
    /// Every file written, in order.
    pub files: Vec<PathBuf>,
    /// The numbers of `summary.json`.
    pub summary: Summary,
}

struct Out {
    dir: PathBuf,
    files: Vec<PathBuf>,
}

impl Out {
    fn write(&mut self, rel: &str, contents: &[u8]) -> Result<(), String> {
        let path = self.dir.join(rel);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent)
                .map_err(|e| format!("cannot create {}: {e}", parent.display()))?;
        }
        write_atomic(&path, contents)
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        self.files.push(path);
        Ok(())
    }

    fn figure(&mut self, rel: &str, fig: &plots::Figure) -> Result<(), String> {
        let svg = plots::render(fig)?;
        self.write(rel, svg.as_bytes())
    }
}

/// A progress bar over `total` points, drawn only when asked for, stderr is a
/// terminal and the work outlasts a second.
pub fn progress_bar(total: u64, enabled: bool) -> crate::progress::Progress {
    crate::progress::Progress::new(total, "points", enabled)
}

/// Peaks of `|w/V|` (local maxima above both neighbours), ascending in frequency.
pub fn frf_peaks(rows: &[FrfRow]) -> Vec<f64> {
    let mag: Vec<Option<f64>> = rows
        .iter()
        .map(|r| r.result.as_ref().ok().map(|p| p.per_volt.norm()))
        .collect();
    (1..rows.len().saturating_sub(1))
        .filter(|&i| match (mag[i - 1], mag[i], mag[i + 1]) {
            (Some(a), Some(b), Some(c)) => b > a && b >= c,
            _ => false,
        })
        .map(|i| rows[i].freq_hz)
        .collect()
}

fn sweep_scenario(
    name: &str,
    freqs: &[f64],
    pb: &crate::progress::Progress,
    extras: &[crate::strategies::Objective],
) -> Result<(Layout, Evaluator, Vec<Row>), String> {
    let layout = Layout::new(scenarios::builtin(name).map_err(|e| e.to_string())?)
        .map_err(|e| e.to_string())?;
    let ev = Evaluator::new(&layout, EvaluatorOptions::default())?.with_strategies(extras)?;
    pb.set_message(name.to_string());
    let rows = sweep::run_observed(&ev, freqs, &|| pb.inc(1));
    Ok((layout, ev, rows))
}

fn natural(model: &Model, below_hz: f64) -> Result<Vec<f64>, String> {
    let count = model.n_flexural();
    let modes = model
        .natural_frequencies(count)
        .map_err(|e| e.to_string())?;
    let mut f: Vec<f64> = modes.iter().map(|m| m.freq_hz).collect();
    // Keep those below the sweep's top and the next one (for the last band's edge).
    if let Some(k) = f.iter().position(|&x| x > below_hz) {
        f.truncate(k + 1);
    }
    Ok(f)
}

fn scenario_summary(
    layout: &Layout,
    model: &Model,
    rows: &[Row],
    opts: &ReproduceOptions,
    files: Vec<String>,
) -> Result<ScenarioSummary, String> {
    let s = layout.scenario();
    let nat = natural(model, opts.to_hz)?;
    let bare_layout =
        Layout::new(s.bare(crate::evaluate::bare_loss_factor(s).0)).map_err(|e| e.to_string())?;
    let bare_model = Model::new(&bare_layout).map_err(|e| e.to_string())?;
    let bare_nat = natural(&bare_model, opts.to_hz)?;
    let modes = summary::mode_bands(&nat, opts.from_hz, opts.to_hz)
        .into_iter()
        .map(|(m, f, band)| summary::mode_band(rows, m, f, band))
        .collect();
    Ok(ScenarioSummary {
        name: s.name.clone(),
        description: s.description.clone(),
        boundary: format!("{:?}", s.beam.boundary),
        patches: s.patches.iter().map(|p| (p.start, p.end)).collect(),
        natural_frequencies_hz: nat.iter().map(|&f| (f * 1e4).round() / 1e4).collect(),
        bare_natural_frequencies_hz: bare_nat.iter().map(|&f| (f * 1e4).round() / 1e4).collect(),
        damped_modes: model.damped_modes(nat.len()).map_err(|e| e.to_string())?,
        modes,
        paper_root_is_max_share: summary::paper_max_share(rows),
        failures: sweep::failure_summary(rows),
        files,
    })
}

/// Runs the four embedded scenarios and writes everything into `opts.out_dir`.
pub fn reproduce(opts: &ReproduceOptions) -> Result<Reproduced, String> {
    let freqs = Grid::Step {
        from_hz: opts.from_hz,
        to_hz: opts.to_hz,
        step_hz: opts.step_hz,
    }
    .frequencies()?;
    std::fs::create_dir_all(&opts.out_dir)
        .map_err(|e| format!("cannot create {}: {e}", opts.out_dir.display()))?;
    let mut out = Out {
        dir: opts.out_dir.clone(),
        files: Vec::new(),
    };
    let pb = progress_bar(4 * freqs.len() as u64, opts.progress);
    let mut summaries = Vec::new();
    let rel = |p: &Path| {
        p.strip_prefix(&opts.out_dir)
            .unwrap_or(p)
            .to_string_lossy()
            .replace('\\', "/")
    };

    // Validation: sweep, FRF at the tip (Fig. 5).
    let (layout, ev, rows) = sweep_scenario(VALIDATION, &freqs, &pb, &[])?;
    let first = out.files.len();
    out.write(
        &format!("{VALIDATION}/sweep.csv"),
        sweep::csv(&rows, ev.model().n_patches(), true).as_bytes(),
    )?;
    let frf_rows = sweep::frf(ev.model(), 1.0, &freqs)?;
    out.write(
        &format!("{VALIDATION}/frf.csv"),
        sweep::frf_csv(&frf_rows, 1.0).as_bytes(),
    )?;
    let markers = vec![
        Marker {
            label: "paper's model: 25.25, 151 Hz".into(),
            xs: summary::PAPER_MODEL_HZ.to_vec(),
            color: plots::colors::PASSIVE,
        },
        Marker {
            label: "experiment: 26.5, 148.75 Hz".into(),
            xs: summary::EXPERIMENT_HZ.to_vec(),
            color: plots::colors::BARE,
        },
    ];
    out.figure(
        &format!("{VALIDATION}/fig05-frf.svg"),
        &plots::frf(
            "Fig. 5: tip displacement per volt, validation cantilever (patch at xi 0-0.4)",
            &frf_rows,
            1.0,
            markers,
        ),
    )?;
    let files = out.files[first..].iter().map(|p| rel(p)).collect();
    let vs = scenario_summary(&layout, ev.model(), &rows, opts, files)?;
    let validation = summary::Validation::new(&vs.natural_frequencies_hz, &frf_peaks(&frf_rows));
    summaries.push(vs);

    // The three beams.
    let mut beam_rows = Vec::new();
    let mut comparisons = Vec::new();
    let extras: Vec<crate::strategies::Objective> = if opts.strategies {
        vec![
            crate::strategies::Objective::KineticEnergy,
            crate::strategies::Objective::SoundPower,
        ]
    } else {
        Vec::new()
    };
    for (name, label, figs) in BEAMS {
        let (layout, ev, rows) = sweep_scenario(name, &freqs, &pb, &extras)?;
        let first = out.files.len();
        out.write(
            &format!("{name}/sweep.csv"),
            sweep::csv(&rows, ev.model().n_patches(), true).as_bytes(),
        )?;
        let hc = layout.patches()[0].piezo.thickness;
        let extents = layout
            .patches()
            .iter()
            .map(|p| format!("xi {}-{}", p.start, p.end))
            .collect::<Vec<_>>()
            .join(", ");
        out.figure(
            &format!("{name}/fig{:02}-voltage.svg", figs[0]),
            &plots::voltage(
                &format!(
                    "Fig. {}: control voltage and electric field, {label} beam ({extents})",
                    figs[0]
                ),
                &rows,
                hc,
            ),
        )?;
        out.figure(
            &format!("{name}/fig{:02}-loss-factor.svg", figs[1]),
            &plots::loss_factor(
                &format!(
                    "Fig. {}: loss factor, active against passive, {label} beam",
                    figs[1]
                ),
                &rows,
            ),
        )?;
        out.figure(
            &format!("{name}/fig{:02}-kinetic-energy.svg", figs[2]),
            &plots::kinetic_energy(
                &format!("Fig. {}: host kinetic energy, {label} beam, 1 Pa", figs[2]),
                &rows,
            ),
        )?;
        out.figure(
            &format!("{name}/fig{:02}-sound-power.svg", figs[3]),
            &plots::sound_power(
                &format!("Fig. {}: radiated sound power, {label} beam, 1 Pa", figs[3]),
                &rows,
            ),
        )?;
        out.figure(
            &format!("{name}/paper-rule-vs-max.svg"),
            &plots::paper_vs_max(
                &format!("Paper's root rule against the true maximum, {label} beam"),
                &rows,
            ),
        )?;
        let files = out.files[first..].iter().map(|p| rel(p)).collect();
        summaries.push(scenario_summary(&layout, ev.model(), &rows, opts, files)?);
        if opts.strategies {
            use compare::Measure;
            let nat = natural(ev.model(), opts.to_hz)?;
            let bands = summary::mode_bands(&nat, opts.from_hz, opts.to_hz);
            let c = compare::beam(
                name,
                &rows,
                &bands,
                layout.max_voltages().and_then(|v| v.first().copied()),
            );
            let mut figs_out = Vec::new();
            for (file, fig) in [
                (
                    format!("{name}/strategies-kinetic-energy.svg"),
                    compare::spectrum_figure(&format!("Host kinetic energy per strategy, {label} beam, 1 Pa, no voltage limit"), &rows, Measure::KineticEnergy),
                ),
                (
                    format!("{name}/strategies-sound-power.svg"),
                    compare::spectrum_figure(&format!("Radiated sound power per strategy, {label} beam, 1 Pa, no voltage limit"), &rows, Measure::SoundPower),
                ),
                (
                    format!("{name}/third-octave-kinetic-energy.svg"),
                    compare::third_octave_figure(&format!("1/3-octave band kinetic energy per strategy, {label} beam"), &c, Measure::KineticEnergy),
                ),
                (
                    format!("{name}/third-octave-sound-power.svg"),
                    compare::third_octave_figure(&format!("1/3-octave band sound power per strategy, {label} beam"), &c, Measure::SoundPower),
                ),
            ] {
                out.figure(&file, &fig)?;
                figs_out.push(file);
            }
            comparisons.push((c, figs_out));
        }
        beam_rows.push((label, rows));
    }
    pb.finish_and_clear();
    let beams: Vec<(&str, &[Row])> = beam_rows.iter().map(|(l, r)| (*l, r.as_slice())).collect();
    out.figure(
        "fig12-second-variation.svg",
        &plots::second_variation(
            "Fig. 12: second variation of the loss factor at the paper's voltage",
            &beams,
        ),
    )?;

    let mut summary = Summary {
        acld_version: env!("CARGO_PKG_VERSION").to_string(),
        grid: summary::GridSummary {
            from_hz: opts.from_hz,
            to_hz: opts.to_hz,
            step_hz: opts.step_hz,
        },
        switch_on_criterion: summary::SWITCH_ON_CRITERION.into(),
        scenarios: summaries,
        validation: Some(validation),
        claims: Vec::new(),
    };
    summary.claims = summary::claims(&summary);
    let json = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
    out.write("summary.json", json.as_bytes())?;
    let mut md = markdown::report(&summary);
    if opts.strategies {
        let json =
            serde_json::to_string_pretty(&comparisons.iter().map(|(c, _)| c).collect::<Vec<_>>())
                .map_err(|e| e.to_string())?;
        out.write("strategies.json", json.as_bytes())?;
        md.push('\n');
        md.push_str(&compare::markdown(&comparisons));
    }
    out.write("report.md", md.as_bytes())?;
    Ok(Reproduced {
        files: out.files,
        summary,
    })
}
