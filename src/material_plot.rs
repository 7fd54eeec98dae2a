//! The figure of `acld material show`: `G'` and the loss factor against reduced
//! frequency on log-log axes, the model as a curve and the data (if any) as points.
//! Kept apart from [`crate::plots`] (figures of sweeps) so it can move on its own.

use plotters::prelude::*;

/// What to draw: the model's `(f_reduced_hz, G', eta)` curve and the data points.
pub struct MaterialFigure {
    /// Caption.
    pub title: String,
    /// The model, dense in frequency.
    pub model: Vec<(f64, f64, f64)>,
    /// The data (reduced), if any.
    pub data: Vec<(f64, f64, f64)>,
    /// The reference temperature (C) of the reduced frequency, if the model has a shift.
    pub t_ref_c: Option<f64>,
}

fn span(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v
        .filter(|x| x.is_finite() && *x > 0.0)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    (lo / 1.3, hi * 1.3)
}

fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("drawing failed: {e:?}")
}

/// Renders the two panels (G' above, loss factor below) to SVG text.
pub fn render(fig: &MaterialFigure) -> Result<String, String> {
    if fig.model.is_empty() {
        return Err("nothing to draw".into());
    }
    let all = || fig.model.iter().chain(&fig.data);
    let xr = span(all().map(|p| p.0));
    let gr = span(all().map(|p| p.1));
    let er = span(all().map(|p| p.2));
    let x_label = match fig.t_ref_c {
        Some(t) => format!("Reduced frequency f a_T (Hz), T_ref = {t} C"),
        None => "Frequency (Hz)".to_string(),
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (960, 760)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(&fig.title, ("sans-serif", 20)).map_err(err)?;
        let (top, bottom) = root.split_vertically(360);
        for (area, (lo, hi), label, pick) in [
            (&top, gr, "Storage modulus G' (Pa)", 1usize),
            (&bottom, er, "Loss factor (-)", 2usize),
        ] {
            let mut chart = ChartBuilder::on(area)
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(80)
                .build_cartesian_2d((xr.0..xr.1).log_scale(), (lo..hi).log_scale())
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc(x_label.as_str())
                .y_desc(label)
                .x_label_formatter(&|v| crate::plots::tick(*v))
                .y_label_formatter(&|v| crate::plots::tick(*v))
                .draw()
                .map_err(err)?;
            let get = |p: &(f64, f64, f64)| (p.0, if pick == 1 { p.1 } else { p.2 });
            chart
                .draw_series(LineSeries::new(
                    fig.model.iter().map(get),
                    ShapeStyle::from(&RGBColor(0, 114, 178)).stroke_width(2),
                ))
                .map_err(err)?
                .label("model")
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], RGBColor(0, 114, 178))
                });
            if !fig.data.is_empty() {
                chart
                    .draw_series(
                        fig.data
                            .iter()
                            .map(|p| Circle::new(get(p), 3, RGBColor(213, 94, 0).filled())),
                    )
                    .map_err(err)?
                    .label("data")
                    .legend(|(x, y)| Circle::new((x + 10, y), 3, RGBColor(213, 94, 0).filled()));
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(err)?;
        }
        root.present().map_err(err)?;
    }
    Ok(svg)
}
