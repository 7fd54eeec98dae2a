//! The figure of `acld material show`: `G'` and the loss factor against reduced
//! frequency on log-log axes, the model as a curve and the data (if any) as points,
//! two panels of acld-report's [`Figure`] under one caption.

use acld_report::plots::{
    colors, render_stack, Dash, Figure, LegendPosition, Line, Points, YScale,
};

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

/// The positive finite span of `v`, widened by 1.3 each side.
fn span(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v
        .filter(|x| x.is_finite() && *x > 0.0)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    (lo / 1.3, hi * 1.3)
}

/// Renders the two panels (G' above, loss factor below) to SVG text.
pub fn render(fig: &MaterialFigure) -> Result<String, String> {
    if fig.model.is_empty() {
        return Err("nothing to draw".into());
    }
    let all = || fig.model.iter().chain(&fig.data);
    let x_range = span(all().map(|p| p.0));
    let x_label = match fig.t_ref_c {
        Some(t) => format!("Reduced frequency f a_T (Hz), T_ref = {t} C"),
        None => "Frequency (Hz)".to_string(),
    };
    let panel = |y_label: &str, pick: fn(&(f64, f64, f64)) -> f64| {
        let mut f = Figure::new("", &x_label, y_label, YScale::Log);
        f.x_log = true;
        f.x_range = Some(x_range);
        f.y_range = Some(span(all().map(pick)));
        f.lines.push(Line {
            label: "model".into(),
            points: fig.model.iter().map(|p| (p.0, Some(pick(p)))).collect(),
            color: colors::PASSIVE,
            dash: Dash::Solid,
            width: 2,
        });
        if !fig.data.is_empty() {
            f.points.push(Points {
                label: "data".into(),
                points: fig.data.iter().map(|p| (p.0, pick(p))).collect(),
                color: colors::PAPER,
                radius: 3,
            });
        }
        f.legend = LegendPosition::UpperRight;
        f
    };
    let panels = [
        panel("Storage modulus G' (Pa)", |p| p.1),
        panel("Loss factor (-)", |p| p.2),
    ];
    render_stack(&fig.title, (960, 760), &panels)
}
