//! `acld reproduce`: the study pipeline ([`super::scenario`]) on the four embedded
//! scenarios, named as the paper's figures, plus what only the paper has: the
//! validation FRF (Fig. 5), the second variation of the three beams (Fig. 12) and
//! the paper's claims beside acld's numbers.

use super::scenario::{self, Naming};
use super::{
    compare, frf_peaks, frf_sample, markdown, sections, summarize, summary, Context, Out,
    Reproduced, StudyOptions, Subject, BEAMS, VALIDATION,
};
use crate::plots::{self, Marker};
use crate::sweep;
use acld_core::{scenarios, Layout};
use acld_report::data::Sample;
use summary::Summary;

/// An embedded scenario at the options' temperature.
fn embedded(name: &str, opts: &StudyOptions) -> Result<Layout, String> {
    let layout = Layout::new(scenarios::builtin(name).map_err(|e| e.to_string())?)
        .map_err(|e| e.to_string())?;
    scenario::at_temperature(&layout, opts)
}

/// Runs the four embedded scenarios and writes everything into `opts.out_dir`.
pub fn reproduce(opts: &StudyOptions) -> Result<Reproduced, String> {
    let freqs = scenario::frequencies(opts)?;
    let mut out = Out::new(&opts.out_dir)?;
    let pb = super::progress_bar(4 * freqs.len() as u64, opts.progress);
    let mut summaries = Vec::new();
    let range = (opts.from_hz, opts.to_hz);

    // Validation: the sweep, and the FRF at the tip (Fig. 5).
    let dir = format!("{VALIDATION}/");
    let v = scenario::run(
        embedded(VALIDATION, opts)?,
        &dir,
        Naming::SweepOnly,
        opts,
        &freqs,
        &mut out,
        &pb,
    )?;
    let frf_rows = sweep::frf(v.ev.model(), 1.0, &freqs)?;
    out.write(
        &format!("{dir}frf.csv"),
        sweep::frf_csv(&frf_rows, 1.0).as_bytes(),
    )?;
    let markers = vec![
        Marker {
            label: "paper's model: 25.25, 151 Hz".into(),
            xs: acld_report::paper::PAPER_MODEL_HZ.to_vec(),
            color: plots::colors::PASSIVE,
        },
        Marker {
            label: "experiment: 26.5, 148.75 Hz".into(),
            xs: acld_report::paper::EXPERIMENT_HZ.to_vec(),
            color: plots::colors::BARE,
        },
    ];
    out.figure(
        &format!("{dir}fig05-frf.svg"),
        &plots::frf(
            "Fig. 5: tip displacement per volt, validation cantilever (patch at xi 0-0.4)",
            &frf_rows.iter().map(frf_sample).collect::<Vec<_>>(),
            1.0,
            markers,
        ),
    )?;
    let vs = summarize(
        &v.layout,
        v.ev.model(),
        &v.rows,
        range,
        out.relative(v.first_file),
    )?;
    let validation = summary::Validation::new(&vs.natural_frequencies_hz, &frf_peaks(&frf_rows));
    summaries.push(vs);
    // After the summary: its file list (summary.json) stays as it was.
    let slide_md = super::sensitivity::validation_slide(&v.layout, &dir, &mut out)?;

    // The three beams, named as the paper's figures.
    let mut runs = Vec::new();
    for (name, label, figs) in BEAMS {
        let r = scenario::run(
            embedded(name, opts)?,
            &format!("{name}/"),
            Naming::Paper { label, figs },
            opts,
            &freqs,
            &mut out,
            &pb,
        )?;
        let mut files = out.relative(r.first_file);
        files.truncate(r.summary_end - r.first_file);
        summaries.push(summarize(&r.layout, r.ev.model(), &r.rows, range, files)?);
        runs.push((name, label, r));
    }
    pb.finish_and_clear();
    let beams: Vec<(&str, &[Sample])> = runs
        .iter()
        .map(|(_, l, r)| (*l, r.data.as_slice()))
        .collect();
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
    let mut md = markdown::report_with(&summary, &slide_md);
    let comparisons: Vec<(compare::BeamComparison, Vec<String>)> = runs
        .iter()
        .filter_map(|(_, _, r)| r.comparison.clone())
        .collect();
    if opts.strategies {
        let json =
            serde_json::to_string_pretty(&comparisons.iter().map(|(c, _)| c).collect::<Vec<_>>())
                .map_err(|e| e.to_string())?;
        out.write("strategies.json", json.as_bytes())?;
        md.push('\n');
        md.push_str(&compare::markdown(&comparisons));
    }
    let ctx = Context {
        opts,
        subjects: runs
            .iter()
            .map(|(name, label, r)| Subject {
                name,
                label: format!("{label} beam"),
                dir: format!("{name}/"),
                layout: &r.layout,
                natural_hz: &r.natural_hz,
            })
            .collect(),
        reproduce: true,
    };
    md.push_str(&sections(&ctx, &mut out)?);
    out.write("report.md", md.as_bytes())?;
    Ok(Reproduced {
        files: out.files,
        summary,
    })
}
