//! The reports: `acld study` (one scenario) and `acld reproduce` (the paper's four
//! embedded scenarios and the paper's claims) run one pipeline.
//!
//! - [`scenario`]: one scenario swept over the grid, its CSV, its figures (named as
//!   the paper's Figs. 6-18 for the paper beams, generically for a user's scenario)
//!   and its summary; `study` is this on one scenario.
//! - [`paper`]: `reproduce` = [`scenario`] on the embedded scenarios, plus the
//!   validation FRF (Fig. 5), Fig. 12 and the paper's claims.
//! - The sections after the standard report, each in its own file and called by one
//!   line of [`sections`]: [`materials`] (loss factors against temperature),
//!   [`sensitivity`] (which inputs move the answers), [`layouts`] (the best layouts),
//!   `control` (a controller that can be built; feature `control`), `tuning` (tuned
//!   and fitted controllers against the ideal strategies; feature `control`).
//!
//! Every file is written whole (a temporary file in the same directory, then a
//! rename); files already in the output directory are replaced, others are left alone.
//! The figures, the summary's numbers and the markdown come from the acld-report
//! crate (re-exported here); this module runs the sweeps and turns their rows into
//! the report's plain data ([`sample`], [`frf_sample`]).

pub use acld_report::paper::{BEAMS, VALIDATION};
pub use acld_report::{compare, markdown, summary};

#[cfg(feature = "control")]
pub mod control;
#[cfg(feature = "control")]
pub mod ghm;
pub mod kinematics;
pub mod layouts;
pub mod materials;
pub mod paper;
pub mod scenario;
pub mod sensitivity;
#[cfg(feature = "control")]
pub mod tuning;

use crate::plots;
use crate::sweep::{self, write_atomic, FrfRow, Row};
use acld_core::{Layout, Model};
use acld_report::data::{Bare, FrfSample, Measures, Sample, Voltage};
use std::path::{Path, PathBuf};
use summary::{ScenarioSummary, Summary};

/// A sweep row as the report's plain data: the strategies that succeeded, the bare beam.
pub fn sample(row: &Row) -> Sample {
    let Some(p) = row.point() else {
        return Sample {
            freq_hz: row.freq_hz,
            strategies: Vec::new(),
            bare: None,
        };
    };
    Sample {
        freq_hz: row.freq_hz,
        strategies: p
            .strategies
            .all()
            .iter()
            .filter_map(|(s, o)| {
                let r = o.as_ref()?;
                Some((
                    s.key(),
                    Measures {
                        voltages: r
                            .voltages
                            .iter()
                            .map(|v| Voltage {
                                re: v.re,
                                im: v.im,
                                abs: v.abs,
                            })
                            .collect(),
                        electric_field_v_per_m: r.electric_field_v_per_m.clone(),
                        loss_factor: r.loss_factor,
                        kinetic_energy_db: r.kinetic_energy_db,
                        sound_power_db: r.sound_power_db,
                        second_variation_re: r.second_variation_re,
                    },
                ))
            })
            .collect(),
        bare: Some(Bare {
            kinetic_energy_db: p.bare.kinetic_energy_db,
            sound_power_db: p.bare.sound_power_db,
        }),
    }
}

/// Every row as [`sample`].
pub fn samples(rows: &[Row]) -> Vec<Sample> {
    rows.iter().map(sample).collect()
}

/// A frequency-response row as the report's plain data.
pub fn frf_sample(row: &FrfRow) -> FrfSample {
    FrfSample {
        freq_hz: row.freq_hz,
        per_volt_abs: row.result.as_ref().ok().map(|p| p.per_volt.norm()),
    }
}

/// Which sections follow the standard report (each costs run time; see its module).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sections {
    /// [`materials`]: the loss factors against temperature with a WLF-shifted modulus.
    pub materials: bool,
    /// [`sensitivity`]: a table of d ln y / d ln p per scenario.
    pub sensitivity: bool,
    /// [`layouts`]: a short layout search per scenario and objective (feature `design`).
    pub layouts: bool,
    /// [`kinematics`]: the paper's kinematics against the layerwise ones (`reproduce`).
    pub kinematics: bool,
    /// `control`: feedback designs beside the ideal strategies (`reproduce`, feature
    /// `control`).
    pub control: bool,
    /// `tuning`: the tuned PD and the fitted controllers against the ideal strategies
    /// (`reproduce`, feature `control`).
    pub tuning: bool,
}

impl Sections {
    /// Every section.
    pub const ALL: Sections = Sections {
        materials: true,
        sensitivity: true,
        layouts: true,
        kinematics: true,
        control: true,
        tuning: true,
    };
    /// None: the standard report only.
    pub const NONE: Sections = Sections {
        materials: false,
        sensitivity: false,
        layouts: false,
        kinematics: false,
        control: false,
        tuning: false,
    };
}

impl Default for Sections {
    fn default() -> Self {
        Sections::ALL
    }
}

/// What [`study`] and [`reproduce`] do, and where. The default is the paper's grid
/// (1 to 1000 Hz at 0.5 Hz) into `out/`.
#[derive(Clone, Debug)]
pub struct StudyOptions {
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
    /// Also the minimum-KE and minimum-sound-power strategies, their figures, the
    /// 1/3-octave comparison (and in `reproduce`, `strategies.json`).
    pub strategies: bool,
    /// Temperature (C) of every viscoelastic layer, if given: it moves moduli with a
    /// `wlf` or `arrhenius` shift (the paper's Eq. 24 has none), and the materials
    /// section adds it to its temperatures.
    pub temperature_c: Option<f64>,
    /// The sections after the standard report.
    pub sections: Sections,
}

/// The options of [`reproduce`]: the same as [`study`]'s.
pub type ReproduceOptions = StudyOptions;

impl Default for StudyOptions {
    fn default() -> Self {
        StudyOptions {
            out_dir: PathBuf::from("out"),
            from_hz: 1.0,
            to_hz: 1000.0,
            step_hz: 0.5,
            progress: false,
            strategies: false,
            temperature_c: None,
            sections: Sections::default(),
        }
    }
}

/// What [`study`] or [`reproduce`] wrote.
#[derive(Clone, Debug)]
pub struct Reproduced {
    /// Every file written, in order.
    pub files: Vec<PathBuf>,
    /// The numbers of `summary.json`.
    pub summary: Summary,
}

/// The output directory and the files written into it, in order.
pub struct Out {
    dir: PathBuf,
    files: Vec<PathBuf>,
}

impl Out {
    fn new(dir: &Path) -> Result<Out, String> {
        crate::output::create_directory(dir)
            .map_err(|e| format!("cannot write into {}: {e}", dir.display()))?;
        Ok(Out {
            dir: dir.to_path_buf(),
            files: Vec::new(),
        })
    }

    /// Writes `rel` (relative to the output directory) whole.
    pub fn write(&mut self, rel: &str, contents: &[u8]) -> Result<(), String> {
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

    /// Renders `fig` and writes it as SVG.
    pub fn figure(&mut self, rel: &str, fig: &plots::Figure) -> Result<(), String> {
        let svg = plots::render(fig)?;
        self.write(rel, svg.as_bytes())
    }

    /// How many files have been written.
    pub fn len(&self) -> usize {
        self.files.len()
    }

    /// Whether no file has been written yet.
    pub fn is_empty(&self) -> bool {
        self.files.is_empty()
    }

    /// The files written from index `from` on, relative to the output directory.
    pub fn relative(&self, from: usize) -> Vec<String> {
        self.files[from..]
            .iter()
            .map(|p| {
                p.strip_prefix(&self.dir)
                    .unwrap_or(p)
                    .to_string_lossy()
                    .replace('\\', "/")
            })
            .collect()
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

/// The damped modes, on the model's own discretization.
fn damped_modes(model: &Model, count: usize) -> Result<Vec<acld_core::DampedMode>, String> {
    model.damped_modes(count).map_err(|e| e.to_string())
}

/// The natural frequencies below `below_hz` and the next one (the last band's edge).
pub(crate) fn natural(model: &Model, below_hz: f64) -> Result<Vec<f64>, String> {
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

/// The summary of one scenario's sweep: natural frequencies (treated and bare), damped
/// modes, the mode-band table, and `files` (relative to the output directory).
pub(crate) fn summarize(
    layout: &Layout,
    model: &Model,
    rows: &[Row],
    (from_hz, to_hz): (f64, f64),
    files: Vec<String>,
) -> Result<ScenarioSummary, String> {
    let s = layout.scenario();
    let data = samples(rows);
    let nat = natural(model, to_hz)?;
    let bare_layout =
        Layout::new(s.bare(crate::evaluate::bare_loss_factor(s).0)).map_err(|e| e.to_string())?;
    let bare_model = Model::new(&bare_layout).map_err(|e| e.to_string())?;
    let bare_nat = natural(&bare_model, to_hz)?;
    let modes = summary::mode_bands(&nat, from_hz, to_hz)
        .into_iter()
        .map(|(m, f, band)| summary::mode_band(&data, m, f, band))
        .collect();
    Ok(ScenarioSummary {
        name: s.name.clone(),
        description: s.description.clone(),
        boundary: format!("{:?}", s.beam.boundary),
        patches: s.patches.iter().map(|p| (p.start, p.end)).collect(),
        natural_frequencies_hz: nat.iter().map(|&f| (f * 1e4).round() / 1e4).collect(),
        bare_natural_frequencies_hz: bare_nat.iter().map(|&f| (f * 1e4).round() / 1e4).collect(),
        damped_modes: damped_modes(model, nat.len())?,
        modes,
        paper_root_is_max_share: summary::paper_max_share(&data),
        failures: sweep::failure_summary(rows),
        files,
    })
}

/// One scenario a section works on: each paper beam in `reproduce`, the user's
/// scenario in `study`.
pub struct Subject<'a> {
    /// Scenario name.
    pub name: &'a str,
    /// How the report names it ("simply supported", or the name in backquotes).
    pub label: String,
    /// Where its files go, relative to the output directory ("" or "paper-ss/").
    pub dir: String,
    /// Its layout, as swept.
    pub layout: &'a Layout,
    /// Its natural frequencies (Hz), as in the summary.
    pub natural_hz: &'a [f64],
}

/// What every section sees.
pub struct Context<'a> {
    /// The options of the run.
    pub opts: &'a StudyOptions,
    /// The scenarios of the report.
    pub subjects: Vec<Subject<'a>>,
    /// `reproduce` (the paper beams, with the example WLF material in
    /// [`materials`]) or `study` (the user's own scenario).
    pub reproduce: bool,
}

/// The sections after the standard report, in order. Each writes its own files
/// through `out` and returns its markdown ("" to say nothing): one line per section.
fn sections(ctx: &Context, out: &mut Out) -> Result<String, String> {
    let mut md = String::new();
    md.push_str(&materials::section(ctx, out)?);
    md.push_str(&sensitivity::section(ctx, out)?);
    md.push_str(&layouts::section(ctx, out)?);
    if ctx.reproduce && ctx.opts.sections.kinematics {
        md.push_str(&kinematics::section(
            ctx.opts.from_hz,
            ctx.opts.to_hz,
            ctx.opts.step_hz,
        )?);
    }
    #[cfg(feature = "control")]
    md.push_str(&control::section(ctx, out)?);
    #[cfg(feature = "control")]
    md.push_str(&tuning::section(ctx, out)?);
    Ok(md)
}

/// `acld study`: one scenario (any boundary, any number of patches, limits or
/// none) swept over a grid, with the figures and report of `reproduce`: the
/// voltage and field of each patch, loss factor, kinetic energy, sound power, the
/// paper's rule against the maximum (where the rule applies: one patch, no
/// limit), the strategies and their 1/3-octave bands, the damped modes, the
/// sections ([`Sections`]), `summary.json` and `report.md`. A curve a strategy has
/// no value for (the paper's rule on several patches) is left out of the figures.
pub fn study(layout: &Layout, opts: &StudyOptions) -> Result<Reproduced, String> {
    scenario::study(layout, opts)
}

/// `acld reproduce`: [`study`]'s pipeline on the four embedded scenarios (named as
/// the paper's figures), the validation FRF (Fig. 5), Fig. 12, the paper's claims
/// beside acld's numbers, `summary.json`, `strategies.json` and `report.md`.
pub fn reproduce(opts: &ReproduceOptions) -> Result<Reproduced, String> {
    paper::reproduce(opts)
}

/// `|V_k|` of patch `k` for every strategy that has it (left axis) and the field
/// `|V_k| / h_c` (right axis).
pub(crate) fn patch_voltage(
    title: &str,
    data: &[Sample],
    k: usize,
    piezo_thickness: f64,
) -> plots::Figure {
    use plots::{colors, Dash, Line, YScale};
    let mut f = plots::Figure::new(
        title,
        plots::FREQ,
        &format!("Control voltage amplitude |V_{}| (V)", k + 1),
        YScale::Log,
    );
    if let (Some(a), Some(b)) = (data.first(), data.last()) {
        if b.freq_hz > a.freq_hz {
            f.x_range = Some((a.freq_hz, b.freq_hz));
        }
    }
    f.secondary = Some(("Electric field |V|/h_c (V/m)".into(), 1.0 / piezo_thickness));
    for (key, label, color, dash) in [
        (
            "paper",
            "paper's rule (smaller root of Eq. 23)",
            colors::PAPER,
            Dash::Solid,
        ),
        ("max", "maximum loss factor", colors::MAX, Dash::Dashed),
        (
            "min_ke",
            "minimum kinetic energy",
            colors::PASSIVE,
            Dash::Dotted,
        ),
        (
            "min_power",
            "minimum sound power",
            colors::OTHER,
            Dash::LongDash,
        ),
    ] {
        f.lines.push(Line {
            label: label.into(),
            points: data
                .iter()
                .map(|d| {
                    (
                        d.freq_hz,
                        d.strategy(key)
                            .and_then(|m| m.voltages.get(k))
                            .map(|v| v.abs),
                    )
                })
                .collect(),
            color,
            dash,
            width: 2,
        });
    }
    f.legend = plots::LegendPosition::LowerLeft;
    f
}
