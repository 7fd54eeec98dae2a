//! Figures of a study (plotters, SVG): a tornado per quantity, and the slide study.

use crate::{SlideRow, Study};
use plotters::prelude::*;

/// Figure size (pixels).
const SIZE: (u32, u32) = (900, 600);

fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("drawing failed: {e:?}")
}

/// At most this many inputs in a tornado (the largest effects).
pub const TORNADO_ROWS: usize = 15;

/// The tornado of quantity `i`: for each input (largest effect on top), the change
/// of the quantity at the low (blue) and high (red) end of the input's range.
pub fn tornado(study: &Study, i: usize, title: &str) -> Result<String, String> {
    let q = &study.quantities[i];
    let rows: Vec<usize> = study
        .ranked(i)
        .into_iter()
        .take(TORNADO_ROWS)
        .filter(|&r| study.inputs[r].largest_change(study, i) > 0.0)
        .collect();
    let change = |v: Option<f64>| v.map(|v| study.change(i, v));
    let m = rows
        .iter()
        .map(|&r| study.inputs[r].largest_change(study, i))
        .fold(0.0, f64::max);
    let m = if m > 0.0 { m * 1.1 } else { 1.0 };
    let names: Vec<String> = rows.iter().map(|&r| study.inputs[r].key.clone()).collect();
    let n = rows.len().max(1);
    let unit = if q.quantity.is_db() { "dB" } else { "%" };
    let range = format!(
        "+-{}% (positions +-{} mm)",
        study.range_fraction * 100.0,
        study.range_mm
    );
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("{title}: {} = {:.5}", q.key, q.nominal),
                ("sans-serif", 20),
            )
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(290)
            .build_cartesian_2d(-m..m, 0.0..n as f64)
            .map_err(err)?;
        let label = |y: &f64| {
            // Rows from the top: row r is centred at n - r - 0.5.
            let r = (n as f64 - y - 0.5).round();
            if (n as f64 - y - 0.5 - r).abs() < 1e-6 && r >= 0.0 {
                names.get(r as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        };
        let y_ticks: Vec<f64> = (0..n).map(|r| n as f64 - r as f64 - 0.5).collect();
        chart
            .configure_mesh()
            .disable_y_mesh()
            .y_labels(0)
            .x_desc(format!(
                "change of {} over the input's {range} ({unit})",
                q.key
            ))
            .axis_desc_style(("sans-serif", 15))
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(err)?;
        // Row labels, drawn by hand at the row centres.
        for y in &y_ticks {
            let (px, py) = chart.backend_coord(&(-m, *y));
            root.draw(&Text::new(
                label(y),
                (px - 8, py),
                ("sans-serif", 13).into_font().into_text_style(&root).pos(
                    plotters::style::text_anchor::Pos::new(
                        plotters::style::text_anchor::HPos::Right,
                        plotters::style::text_anchor::VPos::Center,
                    ),
                ),
            ))
            .map_err(err)?;
        }
        let low_colour = RGBColor(31, 119, 180);
        let high_colour = RGBColor(214, 39, 40);
        for (row, &r) in rows.iter().enumerate() {
            let e = &study.inputs[r].effects[i];
            let y0 = n as f64 - row as f64 - 0.85;
            let y1 = n as f64 - row as f64 - 0.15;
            for (v, c) in [(change(e.low), low_colour), (change(e.high), high_colour)] {
                if let Some(v) = v {
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(0.0_f64.min(v), y0), (0.0_f64.max(v), y1)],
                            c.mix(0.8).filled(),
                        )))
                        .map_err(err)?;
                }
            }
        }
        chart
            .draw_series(LineSeries::new([(0.0, 0.0), (0.0, n as f64)], BLACK))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(-m, n as f64), (-m, n as f64)],
                low_colour.filled(),
            )))
            .map_err(err)?
            .label("input at the low end")
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 6), (x + 18, y + 6)], low_colour.filled())
            });
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(-m, n as f64), (-m, n as f64)],
                high_colour.filled(),
            )))
            .map_err(err)?
            .label("input at the high end")
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 6), (x + 18, y + 6)], high_colour.filled())
            });
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// f1 and f2 against the patch start (two panels), with the paper's model values
/// (25.25 and 151 Hz, Liao and Wang's Fig. 5 validation) as dashed lines.
pub fn slide(rows: &[SlideRow], title: &str, paper: Option<(f64, f64)>) -> Result<String, String> {
    if rows.is_empty() {
        return Err("no rows to draw".into());
    }
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(title, ("sans-serif", 20)).map_err(err)?;
        let panels = root.split_evenly((2, 1));
        let x0 = rows.first().map(|r| r.start_xi).unwrap_or(0.0);
        let x1 = rows.last().map(|r| r.start_xi).unwrap_or(1.0);
        for (k, area) in panels.iter().enumerate() {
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
            let mut chart = ChartBuilder::on(area)
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(x0..x1.max(x0 + 1e-9), (lo - pad)..(hi + pad))
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc("patch start xi1 (patch length kept)")
                .y_desc(if k == 0 { "f1 (Hz)" } else { "f2 (Hz)" })
                .axis_desc_style(("sans-serif", 14))
                .label_style(("sans-serif", 12))
                .draw()
                .map_err(err)?;
            chart
                .draw_series(LineSeries::new(
                    rows.iter().zip(&ys).map(|(r, y)| (r.start_xi, *y)),
                    RGBColor(31, 119, 180).stroke_width(2),
                ))
                .map_err(err)?
                .label("acld")
                .legend(|(x, y)| {
                    PathElement::new(
                        [(x, y), (x + 20, y)],
                        RGBColor(31, 119, 180).stroke_width(2),
                    )
                });
            if let Some(p) = p {
                let dashes = (0..40).map(|i| {
                    let a = x0 + (x1 - x0) * i as f64 / 40.0;
                    let b = a + (x1 - x0) / 80.0;
                    PathElement::new([(a, p), (b, p)], BLACK)
                });
                chart.draw_series(dashes).map_err(err)?;
                chart
                    .draw_series(std::iter::once(PathElement::new([(x0, p), (x0, p)], BLACK)))
                    .map_err(err)?
                    .label(format!("paper's model ({p} Hz)"))
                    .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK));
            }
            chart
                .configure_series_labels()
                .position(if k == 0 {
                    SeriesLabelPosition::UpperRight
                } else {
                    SeriesLabelPosition::UpperMiddle
                })
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 12))
                .draw()
                .map_err(err)?;
        }
        root.present().map_err(err)?;
    }
    Ok(svg)
}
