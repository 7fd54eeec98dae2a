//! Figures of a study (acld-report's [`Figure`], SVG): a tornado per quantity, and
//! the slide study.

use crate::{SlideRow, Study};
use acld_report::plots::{self, BarSeries, Dash, Figure, HBars, LegendPosition, Line, YScale};
use acld_report::plotters::style::RGBColor;

/// Figure size of the slide study (pixels).
const SIZE: (u32, u32) = (900, 600);

/// At most this many inputs in a tornado (the largest effects).
pub const TORNADO_ROWS: usize = 15;

/// Colour of the bars at the low end of an input's range.
pub const LOW: RGBColor = RGBColor(31, 119, 180);
/// Colour of the bars at the high end of an input's range.
pub const HIGH: RGBColor = RGBColor(214, 39, 40);

/// The tornado of quantity `i` as a figure: for each input (largest effect on top),
/// the change of the quantity at the low (blue) and high (red) end of the input's
/// range, as bars from 0.
pub fn tornado_figure(study: &Study, i: usize, title: &str) -> Figure {
    let q = &study.quantities[i];
    let rows: Vec<usize> = study
        .ranked(i)
        .into_iter()
        .take(TORNADO_ROWS)
        .filter(|&r| study.inputs[r].largest_change(study, i) > 0.0)
        .collect();
    let unit = if q.quantity.is_db() { "dB" } else { "%" };
    let range = format!(
        "+-{}% (positions +-{} mm)",
        study.range_fraction * 100.0,
        study.range_mm
    );
    let mut f = Figure::new(
        &format!("{title}: {} = {:.5}", q.key, q.nominal),
        &format!("change of {} over the input's {range} ({unit})", q.key),
        "",
        YScale::Linear,
    );
    let ends = |end: fn(&crate::Effect) -> Option<f64>| -> Vec<Option<f64>> {
        rows.iter()
            .map(|&r| end(&study.inputs[r].effects[i]).map(|v| study.change(i, v)))
            .collect()
    };
    f.hbars = Some(HBars {
        categories: rows.iter().map(|&r| study.inputs[r].key.clone()).collect(),
        base: 0.0,
        series: vec![
            BarSeries {
                label: "input at the low end".into(),
                values: ends(|e| e.low),
                color: LOW,
            },
            BarSeries {
                label: "input at the high end".into(),
                values: ends(|e| e.high),
                color: HIGH,
            },
        ],
    });
    f.legend = LegendPosition::LowerRight;
    f
}

/// The tornado of quantity `i` (see [`tornado_figure`]) as SVG text.
pub fn tornado(study: &Study, i: usize, title: &str) -> Result<String, String> {
    plots::render(&tornado_figure(study, i, title))
}

/// f1 and f2 against the patch start (two panels), with the paper's model values
/// (25.25 and 151 Hz, Liao and Wang's Fig. 5 validation) as dashed lines.
pub fn slide(rows: &[SlideRow], title: &str, paper: Option<(f64, f64)>) -> Result<String, String> {
    if rows.is_empty() {
        return Err("no rows to draw".into());
    }
    let x0 = rows.first().map(|r| r.start_xi).unwrap_or(0.0);
    let x1 = rows
        .last()
        .map(|r| r.start_xi)
        .unwrap_or(1.0)
        .max(x0 + 1e-9);
    let panels: Vec<Figure> = (0..2)
        .map(|k| {
            let ys: Vec<f64> = rows
                .iter()
                .map(|r| if k == 0 { r.f1_hz } else { r.f2_hz })
                .collect();
            let p = paper.map(|(a, b)| if k == 0 { a } else { b });
            let lo = ys.iter().copied().chain(p).fold(f64::INFINITY, f64::min);
            let hi = ys
                .iter()
                .copied()
                .chain(p)
                .fold(f64::NEG_INFINITY, f64::max);
            let pad = (hi - lo).max(1e-9) * 0.08;
            let mut f = Figure::new(
                "",
                "patch start xi1 (patch length kept)",
                if k == 0 { "f1 (Hz)" } else { "f2 (Hz)" },
                YScale::Linear,
            );
            f.x_range = Some((x0, x1));
            f.y_range = Some((lo - pad, hi + pad));
            f.lines.push(Line {
                label: "acld".into(),
                points: rows
                    .iter()
                    .zip(&ys)
                    .map(|(r, y)| (r.start_xi, Some(*y)))
                    .collect(),
                color: LOW,
                dash: Dash::Solid,
                width: 2,
            });
            if let Some(p) = p {
                f.lines.push(Line {
                    label: format!("paper's model ({p} Hz)"),
                    points: vec![(x0, Some(p)), (x1, Some(p))],
                    color: RGBColor(0, 0, 0),
                    dash: Dash::Dashed,
                    width: 1,
                });
            }
            f.legend = if k == 0 {
                LegendPosition::UpperRight
            } else {
                LegendPosition::UpperMiddle
            };
            f
        })
        .collect();
    plots::render_stack(title, SIZE, &panels)
}
