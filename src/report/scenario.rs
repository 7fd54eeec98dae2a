//! One scenario through the pipeline: the sweep, `sweep.csv`, the figures and the
//! summary. `study` is this on the user's scenario; `reproduce` runs it on each
//! embedded scenario with the paper's figure names ([`Naming::Paper`]).

use super::{
    compare, markdown, natural, patch_voltage, samples, sections, summarize, summary, Context, Out,
    Reproduced, StudyOptions, Subject,
};
use crate::evaluate::{Evaluator, EvaluatorOptions};
use crate::plots;
use crate::progress::Progress;
use crate::sweep::{self, Grid, Row};
use acld_core::{Layout, Objective};
use acld_report::data::Sample;
use summary::Summary;

/// How a scenario's figures are named and titled.
#[derive(Clone, Copy, Debug)]
pub enum Naming<'a> {
    /// A paper beam: `figNN-voltage.svg` and so on, titled "Fig. NN: .., LABEL beam";
    /// `figs` are the paper's figure numbers of voltage, loss factor, kinetic energy
    /// and sound power.
    Paper {
        /// "simply supported", "clamped", "cantilever".
        label: &'a str,
        /// The paper's figure numbers.
        figs: [u32; 4],
    },
    /// The sweep only (the validation cantilever: its figure is the FRF).
    SweepOnly,
    /// A user's scenario: `voltage-patchK.svg`, `loss-factor.svg`, ...
    Study,
}

/// A swept scenario and what was written for it.
pub struct Run {
    /// The layout swept.
    pub layout: Layout,
    /// Its evaluator (the model inside).
    pub ev: Evaluator,
    /// The sweep's rows.
    pub rows: Vec<Row>,
    /// The rows as the report's data.
    pub data: Vec<Sample>,
    /// Natural frequencies below the grid's top and the next one.
    pub natural_hz: Vec<f64>,
    /// Index of its first file in the output.
    pub first_file: usize,
    /// Index after the last file its summary lists (the paper beams' summaries
    /// leave the strategy figures out).
    pub summary_end: usize,
    /// The strategy comparison and its figures, when asked for.
    pub comparison: Option<(compare::BeamComparison, Vec<String>)>,
    /// The figures' captions and files (for the study's report).
    pub captions: Vec<(String, String)>,
}

/// The grid of the options.
pub fn frequencies(opts: &StudyOptions) -> Result<Vec<f64>, String> {
    Ok(Grid::Step {
        from_hz: opts.from_hz,
        to_hz: opts.to_hz,
        step_hz: opts.step_hz,
    }
    .frequencies()?)
}

/// The layout at the options' temperature, if one is given.
pub fn at_temperature(layout: &Layout, opts: &StudyOptions) -> Result<Layout, String> {
    match opts.temperature_c {
        None => Ok(layout.clone()),
        Some(t) => Layout::new(layout.scenario().clone().with_temperature(t))
            .map_err(|e| format!("at --temperature {t}: {e}")),
    }
}

/// Sweeps `layout` over `freqs` and writes its CSV and figures under `dir`
/// ("" or "NAME/").
pub fn run(
    layout: Layout,
    dir: &str,
    naming: Naming,
    opts: &StudyOptions,
    freqs: &[f64],
    out: &mut Out,
    pb: &Progress,
) -> Result<Run, String> {
    let extras: Vec<Objective> = if opts.strategies && !matches!(naming, Naming::SweepOnly) {
        vec![Objective::KineticEnergy, Objective::SoundPower]
    } else {
        Vec::new()
    };
    let ev = Evaluator::new(&layout, EvaluatorOptions::default())?.with_strategies(&extras)?;
    let name = layout.scenario().name.clone();
    pb.set_message(name.clone());
    let rows = sweep::run_observed(&ev, freqs, &|| pb.inc(1));
    let data = samples(&rows);
    let first_file = out.len();
    out.write(
        &format!("{dir}sweep.csv"),
        sweep::csv(&rows, ev.model().n_patches(), true).as_bytes(),
    )?;
    let natural_hz = natural(ev.model(), opts.to_hz)?;
    let mut run = Run {
        layout,
        ev,
        rows,
        data,
        natural_hz,
        first_file,
        summary_end: 0,
        comparison: None,
        captions: Vec::new(),
    };
    match naming {
        Naming::SweepOnly => run.summary_end = out.len(),
        Naming::Paper { label, figs } => paper_figures(&mut run, dir, label, figs, opts, out)?,
        Naming::Study => study_figures(&mut run, opts, out)?,
    }
    Ok(run)
}

/// The comparison of the strategies over the mode bands and 1/3-octave bands.
fn comparison(run: &Run, name: &str, opts: &StudyOptions) -> compare::BeamComparison {
    let bands = summary::mode_bands(&run.natural_hz, opts.from_hz, opts.to_hz);
    compare::beam(
        name,
        &run.data,
        &bands,
        run.layout.max_voltages().and_then(|v| v.first().copied()),
    )
}

/// Figs. 6-18 of one paper beam, then (with the strategies) their comparison.
fn paper_figures(
    run: &mut Run,
    dir: &str,
    label: &str,
    figs: [u32; 4],
    opts: &StudyOptions,
    out: &mut Out,
) -> Result<(), String> {
    let data = &run.data;
    let hc = run.layout.patches()[0].piezo.thickness;
    let extents = run
        .layout
        .patches()
        .iter()
        .map(|p| format!("xi {}-{}", p.start, p.end))
        .collect::<Vec<_>>()
        .join(", ");
    out.figure(
        &format!("{dir}fig{:02}-voltage.svg", figs[0]),
        &plots::voltage(
            &format!(
                "Fig. {}: control voltage and electric field, {label} beam ({extents})",
                figs[0]
            ),
            data,
            hc,
        ),
    )?;
    out.figure(
        &format!("{dir}fig{:02}-loss-factor.svg", figs[1]),
        &plots::loss_factor(
            &format!(
                "Fig. {}: loss factor, active against passive, {label} beam",
                figs[1]
            ),
            data,
        ),
    )?;
    out.figure(
        &format!("{dir}fig{:02}-kinetic-energy.svg", figs[2]),
        &plots::kinetic_energy(
            &format!("Fig. {}: host kinetic energy, {label} beam, 1 Pa", figs[2]),
            data,
        ),
    )?;
    out.figure(
        &format!("{dir}fig{:02}-sound-power.svg", figs[3]),
        &plots::sound_power(
            &format!("Fig. {}: radiated sound power, {label} beam, 1 Pa", figs[3]),
            data,
        ),
    )?;
    out.figure(
        &format!("{dir}paper-rule-vs-max.svg"),
        &plots::paper_vs_max(
            &format!("Paper's root rule against the true maximum, {label} beam"),
            data,
        ),
    )?;
    run.summary_end = out.len();
    if opts.strategies {
        use compare::Measure;
        let name = run.layout.scenario().name.clone();
        let c = comparison(run, &name, opts);
        let data = &run.data;
        let mut files = Vec::new();
        for (file, fig) in [
            (
                format!("{dir}strategies-kinetic-energy.svg"),
                compare::spectrum_figure(
                    &format!(
                        "Host kinetic energy per strategy, {label} beam, 1 Pa, no voltage limit"
                    ),
                    data,
                    Measure::KineticEnergy,
                ),
            ),
            (
                format!("{dir}strategies-sound-power.svg"),
                compare::spectrum_figure(
                    &format!(
                        "Radiated sound power per strategy, {label} beam, 1 Pa, no voltage limit"
                    ),
                    data,
                    Measure::SoundPower,
                ),
            ),
            (
                format!("{dir}third-octave-kinetic-energy.svg"),
                compare::third_octave_figure(
                    &format!("1/3-octave band kinetic energy per strategy, {label} beam"),
                    &c,
                    Measure::KineticEnergy,
                ),
            ),
            (
                format!("{dir}third-octave-sound-power.svg"),
                compare::third_octave_figure(
                    &format!("1/3-octave band sound power per strategy, {label} beam"),
                    &c,
                    Measure::SoundPower,
                ),
            ),
        ] {
            out.figure(&file, &fig)?;
            files.push(file);
        }
        run.comparison = Some((c, files));
    }
    Ok(())
}

/// The figures of a user's scenario (any number of patches, limits or none).
fn study_figures(run: &mut Run, opts: &StudyOptions, out: &mut Out) -> Result<(), String> {
    let name = run.layout.scenario().name.clone();
    let data = &run.data;
    let mut figures: Vec<(String, String, plots::Figure)> = Vec::new();
    for (k, p) in run.layout.patches().iter().enumerate() {
        let title = format!(
            "Control voltage and electric field of patch {} (xi {}-{}), `{name}`",
            k + 1,
            p.start,
            p.end
        );
        figures.push((
            format!("control voltage and electric field, patch {}", k + 1),
            format!("voltage-patch{}.svg", k + 1),
            patch_voltage(&title, data, k, p.piezo.thickness),
        ));
    }
    figures.push((
        "loss factor".into(),
        "loss-factor.svg".into(),
        plots::loss_factor(&format!("Loss factor per strategy, `{name}`"), data),
    ));
    if data.iter().any(|d| d.paper().is_some()) {
        figures.push((
            "the paper's root rule against the true maximum".into(),
            "paper-rule-vs-max.svg".into(),
            plots::paper_vs_max(
                &format!("Paper's root rule against the true maximum, `{name}`"),
                data,
            ),
        ));
    }
    figures.push((
        "kinetic energy".into(),
        "kinetic-energy.svg".into(),
        plots::kinetic_energy(&format!("Host kinetic energy, `{name}`"), data),
    ));
    figures.push((
        "sound power".into(),
        "sound-power.svg".into(),
        plots::sound_power(&format!("Radiated sound power, `{name}`"), data),
    ));
    if opts.strategies {
        use compare::Measure;
        let c = comparison(run, &name, opts);
        let data = &run.data;
        let limit = limits_text(run.layout.max_voltages().as_deref());
        let strategy_figures = [
            (
                "kinetic energy per strategy",
                "strategies-kinetic-energy.svg",
                compare::spectrum_figure(
                    &format!("Host kinetic energy per strategy, `{name}`, {limit}"),
                    data,
                    Measure::KineticEnergy,
                ),
            ),
            (
                "sound power per strategy",
                "strategies-sound-power.svg",
                compare::spectrum_figure(
                    &format!("Radiated sound power per strategy, `{name}`, {limit}"),
                    data,
                    Measure::SoundPower,
                ),
            ),
            (
                "1/3-octave band kinetic energy per strategy",
                "third-octave-kinetic-energy.svg",
                compare::third_octave_figure(
                    &format!("1/3-octave band kinetic energy per strategy, `{name}`"),
                    &c,
                    Measure::KineticEnergy,
                ),
            ),
            (
                "1/3-octave band sound power per strategy",
                "third-octave-sound-power.svg",
                compare::third_octave_figure(
                    &format!("1/3-octave band sound power per strategy, `{name}`"),
                    &c,
                    Measure::SoundPower,
                ),
            ),
        ];
        let files = strategy_figures.iter().map(|f| f.1.to_string()).collect();
        for (caption, file, fig) in strategy_figures {
            figures.push((caption.into(), file.into(), fig));
        }
        run.comparison = Some((c, files));
    }
    for (caption, file, mut fig) in figures {
        // A strategy without any value here (the paper's rule on several patches)
        // gets no legend entry.
        fig.lines
            .retain(|l| l.points.iter().any(|(_, y)| y.is_some_and(f64::is_finite)));
        out.figure(&file, &fig)?;
        run.captions.push((caption, file));
    }
    run.summary_end = out.len();
    Ok(())
}

/// `acld study` (see [`super::study`]).
pub fn study(layout: &Layout, opts: &StudyOptions) -> Result<Reproduced, String> {
    let freqs = frequencies(opts)?;
    let layout = at_temperature(layout, opts)?;
    let mut out = Out::new(&opts.out_dir)?;
    let pb = super::progress_bar(freqs.len() as u64, opts.progress);
    let run = run(layout, "", Naming::Study, opts, &freqs, &mut out, &pb)?;
    pb.finish_and_clear();
    let files = out.relative(run.first_file);
    let sc = summarize(
        &run.layout,
        run.ev.model(),
        &run.rows,
        (opts.from_hz, opts.to_hz),
        files,
    )?;
    let grid = summary::GridSummary {
        from_hz: opts.from_hz,
        to_hz: opts.to_hz,
        step_hz: opts.step_hz,
    };
    let summary = Summary {
        acld_version: env!("CARGO_PKG_VERSION").to_string(),
        grid,
        switch_on_criterion: summary::SWITCH_ON_CRITERION.into(),
        scenarios: vec![sc],
        validation: None,
        claims: Vec::new(),
    };
    let json = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
    out.write("summary.json", json.as_bytes())?;
    let extra = run
        .comparison
        .as_ref()
        .map(|c| compare::markdown(std::slice::from_ref(c)))
        .unwrap_or_default();
    let mut md = markdown::study(&summary.scenarios[0], grid, &run.captions, &extra);
    let name = run.layout.scenario().name.clone();
    let ctx = Context {
        opts,
        subjects: vec![Subject {
            name: &name,
            label: format!("`{name}`"),
            dir: String::new(),
            layout: &run.layout,
            natural_hz: &run.natural_hz,
        }],
        reproduce: false,
    };
    md.push_str(&sections(&ctx, &mut out)?);
    out.write("report.md", md.as_bytes())?;
    Ok(Reproduced {
        files: out.files,
        summary,
    })
}

/// The voltage limits for a title: "no voltage limit", "voltage limit 150 V on
/// patch 1", "voltage limit 150 V on patch 1, 20 V on patch 2" (patches without a
/// limit left out).
fn limits_text(limits: Option<&[f64]>) -> String {
    let parts: Vec<String> = limits
        .unwrap_or(&[])
        .iter()
        .enumerate()
        .filter(|(_, v)| v.is_finite())
        .map(|(i, v)| format!("{} V on patch {}", sweep::fmt_num(*v), i + 1))
        .collect();
    if parts.is_empty() {
        "no voltage limit".into()
    } else {
        format!("voltage limit {}", parts.join(", "))
    }
}
