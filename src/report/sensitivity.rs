//! The sensitivity section (issue 20): for each scenario of the report, which inputs
//! move the natural frequencies and the loss factors, d ln y / d ln p by central
//! differences on the model (acld-sensitivity, as `acld sensitivity`), evaluated at
//! the first natural frequency of the treated beam. One table per scenario (the
//! inputs that move the maximum loss factor most, over a +-10% range); every input
//! is in `NAME/sensitivity.json` (the JSON of `acld sensitivity --json`).

use super::{Context, Out};
use acld_sensitivity::{self as sens, At, InputKind, Options, Quantity};
use std::fmt::Write as _;

/// Rows of each table (the JSON has every input).
pub const ROWS: usize = 10;

/// The quantities of the tables, in column order.
fn quantities() -> Vec<Quantity> {
    vec![
        Quantity::NaturalFrequency(1),
        Quantity::NaturalFrequency(2),
        Quantity::PassiveLossFactor,
        Quantity::MaxLossFactor,
        Quantity::MaxVoltage(1),
    ]
}

/// The section's markdown (and `sensitivity.json` per scenario).
pub fn section(ctx: &Context, out: &mut Out) -> Result<String, String> {
    if !ctx.opts.sections.sensitivity || ctx.subjects.is_empty() {
        return Ok(String::new());
    }
    let options = Options::default();
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\n## Sensitivity: which inputs move the answers\n\n\
         The relative sensitivity d ln y / d ln p of the first two natural frequencies, the passive and the maximum \
         loss factor and |V| at the maximum (the eigen maximizer without voltage limits, as `acld sensitivity`) to every scalar input (positions: d ln y per mm of the patch's start or end), \
         by central differences of relative step {} on the model (`acld sensitivity`), at the first natural frequency of the \
         treated beam. The last column is the largest change of the maximum loss factor over a +-{}% range of the input \
         (+-{} mm for positions). The {ROWS} inputs that move it most are shown; `sensitivity.json` beside each \
         scenario's sweep has every input and the changes of every quantity.\n",
        options.step,
        options.range * 100.0,
        options.range_m * 1e3,
    );
    for s in &ctx.subjects {
        let Some(&f1) = s.natural_hz.first() else {
            continue;
        };
        // At f1 rounded to 0.01 Hz: the same point in the table and the JSON.
        let freq_hz = (f1 * 100.0).round() / 100.0;
        let at = At::Freq { freq_hz };
        let qs: Vec<Quantity> = quantities()
            .into_iter()
            .filter(|q| !matches!(q, Quantity::MaxVoltage(k) if *k > s.layout.patches().len()))
            .filter(|q| {
                !s.layout.patches().is_empty() || matches!(q, Quantity::NaturalFrequency(_))
            })
            .collect();
        let study = match sens::sensitivities(s.layout.scenario(), &at, &qs, &options) {
            Ok(st) => st,
            Err(e) => {
                let _ = writeln!(md, "### {}\n\nNo sensitivities: {e}.\n", s.label);
                continue;
            }
        };
        let json =
            serde_json::to_string_pretty(&sens::text::json(&study)).map_err(|e| e.to_string())?;
        out.write(&format!("{}sensitivity.json", s.dir), json.as_bytes())?;
        md.push_str(&table(&study, &s.label, freq_hz));
    }
    Ok(md)
}

/// One scenario's table: the inputs ranked by the change of the maximum loss factor
/// (or of the first quantity when there is none).
fn table(study: &sens::Study, label: &str, freq_hz: f64) -> String {
    let mut s = String::new();
    let rank_by = study
        .quantities
        .iter()
        .position(|q| q.quantity == Quantity::MaxLossFactor)
        .unwrap_or(0);
    let nominal: Vec<String> = study
        .quantities
        .iter()
        .map(|q| format!("{} = {} {}", q.key, fmt(q.nominal), q.unit))
        .collect();
    let _ = writeln!(
        s,
        "### {label}, at {freq_hz} Hz\n\nNominal: {}.\n",
        nominal.join(", ")
    );
    let mut head = String::from("| input | nominal |");
    let mut rule = String::from("|---|---|");
    for q in &study.quantities {
        let _ = write!(head, " d ln {} |", q.key);
        rule.push_str("---|");
    }
    let _ = write!(
        head,
        " {} over the range (%) |",
        study.quantities[rank_by].key
    );
    rule.push_str("---|");
    let _ = writeln!(s, "{head}\n{rule}");
    for r in study.ranked(rank_by).into_iter().take(ROWS) {
        let row = &study.inputs[r];
        let mut line = format!("| `{}` | {} |", row.key, fmt(row.nominal));
        for e in &row.effects {
            let cell = match (e.elasticity, row.kind) {
                (Some(x), InputKind::Relative) => format!("{x:+.3}"),
                (Some(x), InputKind::Position) => format!("{x:+.3}/mm"),
                (None, _) => "-".into(),
            };
            let _ = write!(line, " {cell} |");
        }
        let e = &row.effects[rank_by];
        let change = |v: Option<f64>| {
            v.map_or("-".to_string(), |v| {
                format!("{:+.2}", study.change(rank_by, v))
            })
        };
        let _ = write!(line, " {} / {} |", change(e.low), change(e.high));
        let _ = writeln!(s, "{line}");
    }
    s.push('\n');
    s
}

/// A number in 4 significant digits.
fn fmt(x: f64) -> String {
    if x != 0.0 && (x.abs() >= 1e5 || x.abs() < 1e-3) {
        format!("{x:.3e}")
    } else {
        format!("{}", acld_report::summary::sig(x).unwrap_or(x))
    }
}

/// Step of the patch start in the validation section's slide (xi).
pub const SLIDE_STEP: f64 = 0.01;

/// The other position of the validation patch that the section names: the paper
/// beams' own xi 0.3-0.7 (the patch of the validation length, 0.4, at mid-span).
pub const SLIDE_EXAMPLE_START: f64 = 0.3;

/// The paper's model frequencies of the validation cantilever (Hz), Fig. 5.
fn paper_model_hz() -> (f64, f64) {
    let p = acld_report::paper::PAPER_MODEL_HZ;
    (p[0], p[1])
}

/// The starts of the slide: 0 to `1 - length` in steps of [`SLIDE_STEP`], plus the
/// nominal start and [`SLIDE_EXAMPLE_START`] when they fit and are off the grid.
pub fn slide_starts(nominal_start: f64, length: f64) -> Vec<f64> {
    let top = 1.0 - length;
    let count = (top / SLIDE_STEP + 1e-9).floor() as usize;
    let mut starts: Vec<f64> = (0..=count)
        .map(|i| (i as f64 * SLIDE_STEP * 1e9).round() / 1e9)
        .collect();
    for x in [nominal_start, SLIDE_EXAMPLE_START] {
        if x <= top + 1e-12 && !starts.iter().any(|s| (s - x).abs() < 1e-9) {
            starts.push(x);
        }
    }
    starts.sort_by(f64::total_cmp);
    starts
}

/// Relative difference in percent.
fn pct(a: f64, b: f64) -> f64 {
    100.0 * (a / b - 1.0)
}

/// The validation section's patch slide (issue 20): f1 and f2 of the validation
/// cantilever as its patch (length kept) slides along the beam, against the
/// paper's model frequencies; writes `DIR/slide.csv` and `DIR/slide.svg` and
/// returns the figure and the sentence, every number computed here.
pub fn validation_slide(
    layout: &acld_core::Layout,
    dir: &str,
    out: &mut Out,
) -> Result<String, String> {
    let scenario = layout.scenario();
    let Some(p) = scenario.patches.first() else {
        return Ok(String::new());
    };
    let (start, length) = (p.start, p.end - p.start);
    let rows = sens::slide(scenario, &slide_starts(start, length)).map_err(|e| e.to_string())?;
    let at = |x: f64| rows.iter().find(|r| (r.start_xi - x).abs() < 1e-9);
    let (paper1, paper2) = paper_model_hz();
    // The report's CSV convention (units in brackets); the same numbers as
    // `acld sensitivity validation --slide`.
    let mut csv = String::from("start xi [-],end xi [-],f1 [Hz],f2 [Hz]\n");
    for r in &rows {
        let _ = writeln!(csv, "{},{},{},{}", r.start_xi, r.end_xi, r.f1_hz, r.f2_hz);
    }
    out.write(&format!("{dir}slide.csv"), csv.as_bytes())?;
    let title = format!(
        "Validation cantilever: f1 and f2 as the patch (length {length}) slides along the beam"
    );
    out.write(
        &format!("{dir}slide.svg"),
        sens::figures::slide(&rows, &title, Some((paper1, paper2)))?.as_bytes(),
    )?;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "The paper places the patch only \"near the clamped end\". The figure slides it (length {length} of the beam kept) \
         from the clamped end (start xi 0) until it reaches the free end (start xi {}) in steps of {SLIDE_STEP}: f1 and f2 of acld's model \
         against the patch's start, the paper's model frequencies ({paper1} and {paper2} Hz) dashed (the numbers are in \
         [`{dir}slide.csv`]({dir}slide.csv)).\n",
        sig(1.0 - length)
    );
    figure(
        &mut md,
        "f1 and f2 as the validation patch slides along the beam",
        &format!("{dir}slide.svg"),
    );
    let Some(nominal) = at(start) else {
        return Ok(md);
    };
    // The start on the grid closest to the paper's model: the smallest of the two
    // relative differences' larger one.
    let worst = |r: &sens::SlideRow| pct(r.f1_hz, paper1).abs().max(pct(r.f2_hz, paper2).abs());
    let best = rows
        .iter()
        .filter(|r| r.f1_hz.is_finite() && r.f2_hz.is_finite())
        .min_by(|a, b| worst(a).total_cmp(&worst(b)));
    let mut text = format!(
        "acld's validation cantilever (patch at xi {}-{}) gives {:.2} / {:.2} Hz against the paper's model {paper1} / {paper2} Hz \
         ({:+.1}% / {:+.1}%)",
        sig(nominal.start_xi),
        sig(nominal.end_xi),
        nominal.f1_hz,
        nominal.f2_hz,
        pct(nominal.f1_hz, paper1),
        pct(nominal.f2_hz, paper2)
    );
    if let Some(e) = at(SLIDE_EXAMPLE_START).filter(|e| (e.start_xi - start).abs() > 1e-9) {
        let _ = write!(
            text,
            ", but the same beam with the patch at xi {}-{} gives {:.2} / {:.2} Hz, within {:.1}% / {:.1}% of the paper's model",
            sig(e.start_xi),
            sig(e.end_xi),
            e.f1_hz,
            e.f2_hz,
            pct(e.f1_hz, paper1).abs(),
            pct(e.f2_hz, paper2).abs()
        );
    }
    text.push('.');
    if let Some(b) = best {
        let _ = write!(
            text,
            " Of the starts computed, xi {}-{} comes closest ({:.2} / {:.2} Hz, within {:.1}% / {:.1}%).",
            sig(b.start_xi),
            sig(b.end_xi),
            b.f1_hz,
            b.f2_hz,
            pct(b.f1_hz, paper1).abs(),
            pct(b.f2_hz, paper2).abs()
        );
        let span = |f: fn(&sens::SlideRow) -> f64| {
            let v = rows.iter().map(f).filter(|x| x.is_finite());
            let lo = v.clone().fold(f64::INFINITY, f64::min);
            (lo, v.fold(f64::NEG_INFINITY, f64::max))
        };
        let ((lo1, hi1), (lo2, hi2)) = (span(|r| r.f1_hz), span(|r| r.f2_hz));
        let _ = write!(
            text,
            " Over the slide f1 runs from {lo1:.2} to {hi1:.2} Hz and f2 from {lo2:.2} to {hi2:.2} Hz."
        );
        if worst(b) < 0.5 * worst(nominal) {
            let _ = write!(
                text,
                " The patch's position alone moves the frequencies by more than the gap, and the paper gives it only in words: \
                 the paper's own patch position is a likelier cause of the gap than the model{}.",
                if b.start_xi > 0.25 {
                    format!(
                        " (though the closest match starts the patch at xi {}, not near the clamped end as the paper's text says)",
                        sig(b.start_xi)
                    )
                } else {
                    String::new()
                }
            );
        } else {
            text.push_str(
                " Sliding the patch does not close the gap: the patch position alone does not explain it.",
            );
        }
    }
    let _ = writeln!(md, "{text}\n");
    Ok(md)
}

fn figure(md: &mut String, alt: &str, path: &str) {
    let _ = writeln!(md, "![{alt}]({path})\n");
}

/// A position for prose: at most 4 significant digits, no rounding noise.
fn sig(x: f64) -> String {
    format!("{}", acld_report::summary::sig(x).unwrap_or(x))
}
