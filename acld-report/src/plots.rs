//! SVG figures of sweeps (the paper's Figs. 5 to 18), drawn with plotters' SVG
//! backend only: pure Rust, no system fonts (text is left to the SVG viewer).
//!
//! A [`Figure`] is data (curves, shaded bands, axis titles with units); [`render`]
//! turns it into SVG text. The builders ([`voltage`], [`loss_factor`], ...) make the
//! figures of one scenario's sweep. A figure with [`Figure::hbars`] is a horizontal
//! bar chart instead (a tornado of sensitivities), in the same style.

use crate::data::{FrfSample, Measures, Sample};
use plotters::chart::MeshStyle;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

/// Line colours (a colour-blind-safe palette).
pub mod colors {
    use plotters::style::RGBColor;
    /// The bare beam ("no damping").
    pub const BARE: RGBColor = RGBColor(110, 110, 110);
    /// Passive (`V = 0`).
    pub const PASSIVE: RGBColor = RGBColor(0, 114, 178);
    /// The paper's root rule.
    pub const PAPER: RGBColor = RGBColor(213, 94, 0);
    /// The true maximum.
    pub const MAX: RGBColor = RGBColor(0, 158, 115);
    /// A fourth curve.
    pub const OTHER: RGBColor = RGBColor(204, 121, 167);
    /// Band where the paper's root is the maximum.
    pub const BAND_MAX: RGBColor = RGBColor(0, 158, 115);
    /// Band where the paper's root is the minimum.
    pub const BAND_MIN: RGBColor = RGBColor(213, 94, 0);
}

/// How a curve is stroked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dash {
    /// Continuous.
    Solid,
    /// Dashes.
    Dashed,
    /// Short dashes.
    Dotted,
    /// Long dashes (the paper's dash-dot "no damping" curves).
    LongDash,
}

/// One curve: `(x, y)` points, `None` (or non-positive on a log axis) leaves a gap.
#[derive(Clone, Debug)]
pub struct Line {
    /// Legend text.
    pub label: String,
    /// The points.
    pub points: Vec<(f64, Option<f64>)>,
    /// Colour.
    pub color: RGBColor,
    /// Stroke.
    pub dash: Dash,
    /// Stroke width (px).
    pub width: u32,
}

/// Shaded frequency intervals, one legend entry.
#[derive(Clone, Debug)]
pub struct Bands {
    /// Legend text.
    pub label: String,
    /// `(from, to)` intervals of x.
    pub intervals: Vec<(f64, f64)>,
    /// Colour (drawn translucent).
    pub color: RGBColor,
}

/// A vertical marker line at `x`.
#[derive(Clone, Debug)]
pub struct Marker {
    /// Legend text (one entry per distinct label).
    pub label: String,
    /// Positions.
    pub xs: Vec<f64>,
    /// Colour.
    pub color: RGBColor,
}

/// Points drawn as dots, no line (measured data, poles).
#[derive(Clone, Debug)]
pub struct Points {
    /// Legend text (empty: no legend entry).
    pub label: String,
    /// The points.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub color: RGBColor,
    /// Dot radius (px).
    pub radius: u32,
}

/// The y axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum YScale {
    /// Linear.
    Linear,
    /// Logarithmic (base 10); non-positive values leave gaps.
    Log,
    /// Signed logarithm: linear within `+-threshold`, logarithmic beyond, for data
    /// that change sign and span decades (Fig. 12).
    SymLog {
        /// Half-width of the linear part.
        threshold: f64,
    },
}

/// Where the legend goes.
pub use plotters::chart::SeriesLabelPosition as LegendPosition;

/// A horizontal bar chart: one row per category, the first on top; in each row
/// every series draws a bar from `base` to its value (a tornado: the low and the
/// high end of an input's range on either side of the nominal answer).
#[derive(Clone, Debug)]
pub struct HBars {
    /// Row labels, top to bottom.
    pub categories: Vec<String>,
    /// Where every bar starts (x).
    pub base: f64,
    /// The bars, drawn in order over each other in the rows' bands.
    pub series: Vec<BarSeries>,
}

/// One series of bars: a value (or none: no bar) per category.
#[derive(Clone, Debug)]
pub struct BarSeries {
    /// Legend text.
    pub label: String,
    /// The bar ends, one per category.
    pub values: Vec<Option<f64>>,
    /// Colour.
    pub color: RGBColor,
}

impl HBars {
    /// The x range that shows every bar with 10% to spare, symmetric about `base`
    /// (`base +- 1` when there is no bar).
    pub fn x_range(&self) -> (f64, f64) {
        let m = self
            .series
            .iter()
            .flat_map(|s| s.values.iter().flatten())
            .filter(|v| v.is_finite())
            .map(|v| (v - self.base).abs())
            .fold(0.0, f64::max);
        let m = if m > 0.0 { 1.1 * m } else { 1.0 };
        (self.base - m, self.base + m)
    }
}

/// A figure: title, axis titles with units, curves, bands, markers.
#[derive(Clone, Debug)]
pub struct Figure {
    /// Caption.
    pub title: String,
    /// x-axis title with unit.
    pub x_label: String,
    /// y-axis title with unit.
    pub y_label: String,
    /// The y scale.
    pub y_scale: YScale,
    /// A logarithmic x axis (non-positive x leaves gaps).
    pub x_log: bool,
    /// The x range (`None`: the data's).
    pub x_range: Option<(f64, f64)>,
    /// The y range (`None`: the data's, padded).
    pub y_range: Option<(f64, f64)>,
    /// A right-hand axis showing `factor * y` with this title (e.g. the electric field).
    pub secondary: Option<(String, f64)>,
    /// Curves, drawn in order.
    pub lines: Vec<Line>,
    /// Shaded bands, drawn under the curves.
    pub bands: Vec<Bands>,
    /// Vertical markers.
    pub markers: Vec<Marker>,
    /// Dots, drawn over the curves.
    pub points: Vec<Points>,
    /// Legend position.
    pub legend: LegendPosition,
    /// A horizontal bar chart instead of curves (`x_label` titles the bars' axis,
    /// `y_label`, if not empty, the categories; `x_range` as for curves; the y scale,
    /// lines, bands, markers and points are not drawn).
    pub hbars: Option<HBars>,
}

impl Figure {
    /// An empty figure with these titles.
    pub fn new(title: &str, x_label: &str, y_label: &str, y_scale: YScale) -> Figure {
        Figure {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            y_scale,
            x_log: false,
            x_range: None,
            y_range: None,
            secondary: None,
            lines: Vec::new(),
            bands: Vec::new(),
            markers: Vec::new(),
            points: Vec::new(),
            legend: LegendPosition::UpperRight,
            hbars: None,
        }
    }
}

/// Width and height of every figure (px).
pub const SIZE: (u32, u32) = (960, 560);

fn symlog(y: f64, t: f64) -> f64 {
    y.signum() * (1.0 + y.abs() / t).log10()
}

fn symlog_inv(s: f64, t: f64) -> f64 {
    s.signum() * t * (10f64.powf(s.abs()) - 1.0)
}

/// Tick text: plain for moderate numbers, `1e-3` style otherwise.
pub fn tick(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        let s = format!("{v:.6}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        let s = format!("{v:.2e}");
        // 1.00e-3 -> 1e-3
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = m.trim_end_matches('0').trim_end_matches('.');
        format!("{m}e{e}")
    }
}

/// The visible y value of a point on this scale, if any.
fn visible(y: Option<f64>, scale: YScale) -> Option<f64> {
    let y = y?;
    if !y.is_finite() {
        return None;
    }
    match scale {
        YScale::Linear => Some(y),
        YScale::Log => (y > 0.0).then_some(y),
        YScale::SymLog { .. } => Some(y),
    }
}

/// Whether `x` can be drawn on the x axis.
fn visible_x(x: f64, x_log: bool) -> bool {
    x.is_finite() && (!x_log || x > 0.0)
}

/// Runs of consecutive visible points.
fn segments(points: &[(f64, Option<f64>)], scale: YScale, x_log: bool) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur = Vec::new();
    for &(x, y) in points {
        match visible(y, scale) {
            Some(y) if visible_x(x, x_log) => cur.push((x, y)),
            _ => {
                if !cur.is_empty() {
                    out.push(std::mem::take(&mut cur));
                }
            }
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// `(x range, y range)`.
type Ranges = ((f64, f64), (f64, f64));

fn data_ranges(fig: &Figure) -> Result<Ranges, String> {
    let mut xs = (f64::INFINITY, f64::NEG_INFINITY);
    let mut ys = (f64::INFINITY, f64::NEG_INFINITY);
    let dots = fig
        .points
        .iter()
        .flat_map(|p| &p.points)
        .map(|&(x, y)| (x, Some(y)));
    for (x, y) in fig
        .lines
        .iter()
        .flat_map(|l| l.points.iter().copied())
        .chain(dots)
    {
        if let Some(y) = visible(y, fig.y_scale) {
            if visible_x(x, fig.x_log) {
                xs = (xs.0.min(x), xs.1.max(x));
                ys = (ys.0.min(y), ys.1.max(y));
            }
        }
    }
    let x = fig.x_range.unwrap_or(xs);
    let y = match fig.y_range {
        Some(r) => r,
        None => {
            if !(ys.0.is_finite() && ys.1.is_finite()) {
                return Err(format!("figure `{}` has no data to draw", fig.title));
            }
            match fig.y_scale {
                YScale::Log => {
                    let (lo, hi) = (ys.0.log10(), ys.1.log10());
                    let pad = ((hi - lo) * 0.04).max(0.05);
                    (10f64.powf(lo - pad), 10f64.powf(hi + pad))
                }
                YScale::SymLog { threshold } => {
                    let (lo, hi) = (symlog(ys.0, threshold), symlog(ys.1, threshold));
                    let pad = ((hi - lo) * 0.04).max(0.05);
                    (
                        symlog_inv(lo - pad, threshold),
                        symlog_inv(hi + pad, threshold),
                    )
                }
                YScale::Linear => {
                    let pad = ((ys.1 - ys.0) * 0.05).max(1e-9 * ys.1.abs().max(1.0));
                    (ys.0 - pad, ys.1 + pad)
                }
            }
        }
    };
    if !(x.0.is_finite() && x.1.is_finite() && x.1 > x.0) {
        return Err(format!("figure `{}`: empty x range", fig.title));
    }
    Ok((x, y))
}

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("drawing failed: {e:?}")
}

/// Most points drawn per curve: beyond it a curve is decimated ([`decimate`]).
pub const MAX_DRAWN: usize = 4 * SIZE.0 as usize;

/// At most about [`MAX_DRAWN`] points of `points` (ascending in x) that draw the same
/// curve at the figure's width: per x bucket the first, the lowest and the highest
/// point in order, and a gap where the bucket has one (peaks and gaps survive).
pub fn decimate(points: &[(f64, Option<f64>)]) -> Vec<(f64, Option<f64>)> {
    if points.len() <= MAX_DRAWN {
        return points.to_vec();
    }
    let buckets = MAX_DRAWN / 4;
    let per = points.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(4 * buckets + 1);
    for chunk in points.chunks(per) {
        let mut keep = vec![0];
        let finite = |i: &usize| chunk[*i].1.filter(|y| y.is_finite());
        let idx: Vec<usize> = (0..chunk.len()).filter(|i| finite(i).is_some()).collect();
        if let Some(&lo) = idx
            .iter()
            .min_by(|a, b| finite(a).unwrap().total_cmp(&finite(b).unwrap()))
        {
            keep.push(lo);
        }
        if let Some(&hi) = idx
            .iter()
            .max_by(|a, b| finite(a).unwrap().total_cmp(&finite(b).unwrap()))
        {
            keep.push(hi);
        }
        if let Some(gap) = (0..chunk.len()).find(|i| finite(i).is_none()) {
            keep.push(gap);
        }
        keep.sort_unstable();
        keep.dedup();
        out.extend(keep.into_iter().map(|i| chunk[i]));
    }
    if let (Some(last), Some(end)) = (points.last(), out.last()) {
        if last.0 != end.0 {
            out.push(*last);
        }
    }
    out
}

/// Renders a figure to SVG text (curves of more than [`MAX_DRAWN`] points decimated).
pub fn render(fig: &Figure) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        render_on(&root, fig)?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// Renders panels one above the other, of equal height, under one caption (none if
/// `title` is empty), to SVG text; a panel with an empty title has no caption of its own.
pub fn render_stack(title: &str, size: (u32, u32), panels: &[Figure]) -> Result<String, String> {
    if panels.is_empty() {
        return Err(format!("figure `{title}` has no panels"));
    }
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let root = if title.is_empty() {
            root
        } else {
            root.titled(title, ("sans-serif", 20)).map_err(err)?
        };
        for (area, fig) in root.split_evenly((panels.len(), 1)).iter().zip(panels) {
            render_on(area, fig)?;
        }
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// Draws a figure on a drawing area: the x scale, then the y scale.
fn render_on(root: &Area<'_>, fig: &Figure) -> Result<(), String> {
    if let Some(bars) = &fig.hbars {
        return draw_hbars(root, fig, bars);
    }
    if fig.lines.iter().any(|l| l.points.len() > MAX_DRAWN) {
        let mut small = fig.clone();
        for l in &mut small.lines {
            l.points = decimate(&l.points);
        }
        return render_on(root, &small);
    }
    let ((x0, x1), y) = data_ranges(fig)?;
    if fig.x_log {
        with_y(root, fig, |a: f64, b: f64| (a..b).log_scale(), (x0, x1), y)
    } else {
        with_y(root, fig, |a: f64, b: f64| a..b, (x0, x1), y)
    }
}

fn with_y<X, FX>(
    root: &Area<'_>,
    fig: &Figure,
    make_x: FX,
    x: (f64, f64),
    y: (f64, f64),
) -> Result<(), String>
where
    FX: Fn(f64, f64) -> X,
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
{
    let fmt = |v: &f64| tick(*v);
    match fig.y_scale {
        YScale::Linear => draw(root, fig, make_x, x, |a, b| a..b, y, &fmt),
        YScale::Log => draw(
            root,
            fig,
            make_x,
            x,
            |a: f64, b: f64| (a..b).log_scale(),
            y,
            &fmt,
        ),
        YScale::SymLog { threshold } => draw(
            root,
            fig,
            make_x,
            x,
            |a: f64, b: f64| SymLogCoord {
                lo: a,
                hi: b,
                t: threshold,
            },
            y,
            &fmt,
        ),
    }
}

/// A signed-logarithmic axis: `y -> sign(y) log10(1 + |y|/t)`, ticks at 0 and
/// `+-t 10^k`.
#[derive(Clone, Copy, Debug)]
pub struct SymLogCoord {
    lo: f64,
    hi: f64,
    t: f64,
}

impl Ranged for SymLogCoord {
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let (a, b) = (symlog(self.lo, self.t), symlog(self.hi, self.t));
        let frac = (symlog(*v, self.t) - a) / (b - a);
        limit.0 + (f64::from(limit.1 - limit.0) * frac + 1e-3).floor() as i32
    }

    fn key_points<H: plotters::coord::ranged1d::KeyPointHint>(&self, hint: H) -> Vec<f64> {
        let mut keys = Vec::new();
        if self.lo <= 0.0 && self.hi >= 0.0 {
            keys.push(0.0);
        }
        let top = self.hi.abs().max(self.lo.abs());
        let mut decades = Vec::new();
        let mut m = 10.0 * self.t;
        while m <= top * 1.0001 {
            decades.push(m);
            m *= 10.0;
        }
        // Thin the decades to what the hint allows.
        let room = hint.max_num_points().max(3);
        let every = (2 * decades.len())
            .div_ceil(room.saturating_sub(1).max(1))
            .max(1);
        for (i, m) in decades.iter().enumerate() {
            if i % every != (decades.len() - 1) % every {
                continue;
            }
            for s in [*m, -*m] {
                if s >= self.lo && s <= self.hi {
                    keys.push(s);
                }
            }
        }
        keys.sort_by(f64::total_cmp);
        keys
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

/// The rows of a bar chart: `0..n` from the bottom, ticks at the row centres.
#[derive(Clone, Copy, Debug)]
struct RowsCoord {
    n: usize,
}

impl Ranged for RowsCoord {
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let frac = v / self.n as f64;
        limit.0 + (f64::from(limit.1 - limit.0) * frac + 1e-3).floor() as i32
    }

    fn key_points<H: plotters::coord::ranged1d::KeyPointHint>(&self, _hint: H) -> Vec<f64> {
        (0..self.n).map(|r| r as f64 + 0.5).collect()
    }

    fn range(&self) -> std::ops::Range<f64> {
        0.0..self.n as f64
    }
}

/// Width (px) of the label area left of a bar chart: room for the longest
/// category at 14 px (about 7.5 px a character) and the axis title.
fn category_area(bars: &HBars, y_label: &str) -> u32 {
    let longest = bars
        .categories
        .iter()
        .map(|c| c.chars().count())
        .max()
        .unwrap_or(0);
    let title = if y_label.is_empty() { 0 } else { 30 };
    ((longest as f64 * 7.5) as u32 + 24 + title).clamp(78, SIZE.0 / 2)
}

fn draw_hbars(root: &Area<'_>, fig: &Figure, bars: &HBars) -> Result<(), String> {
    let n = bars.categories.len().max(1);
    let (x0, x1) = fig.x_range.unwrap_or_else(|| bars.x_range());
    if !(x0.is_finite() && x1.is_finite() && x1 > x0 && bars.base.is_finite()) {
        return Err(format!("figure `{}`: empty x range", fig.title));
    }
    let mut builder = ChartBuilder::on(root);
    if !fig.title.is_empty() {
        builder.caption(&fig.title, ("sans-serif", 20));
    }
    builder
        .margin(14)
        .x_label_area_size(50)
        .y_label_area_size(category_area(bars, &fig.y_label));
    let mut chart = builder
        .build_cartesian_2d(x0..x1, RowsCoord { n })
        .map_err(err)?;
    let x_tiny = 1e-9 * x0.abs().max(x1.abs());
    let x_fmt = |v: &f64| tick(if v.abs() < x_tiny { 0.0 } else { *v });
    // Row r from the top is centred at y = n - r - 0.5.
    let row_name = |y: &f64| {
        let r = n as f64 - y - 0.5;
        bars.categories
            .get(r.round().max(0.0) as usize)
            .cloned()
            .unwrap_or_default()
    };
    let mut mesh = chart.configure_mesh();
    mesh.disable_y_mesh()
        .x_desc(&fig.x_label)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&row_name);
    house_style(&mut mesh);
    if !fig.y_label.is_empty() {
        mesh.y_desc(&fig.y_label);
    }
    mesh.draw().map_err(err)?;
    let base = bars.base;
    for s in &bars.series {
        let fill = s.color.mix(0.8).filled();
        let rects = s
            .values
            .iter()
            .take(bars.categories.len())
            .enumerate()
            .filter_map(|(r, v)| v.filter(|v| v.is_finite()).map(|v| (r, v)))
            .map(|(r, v)| {
                let top = (n - r) as f64 - 0.15;
                Rectangle::new([(base.min(v), top - 0.7), (base.max(v), top)], fill)
            });
        chart
            .draw_series(rects)
            .map_err(err)?
            .label(&s.label)
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 22, y + 6)], fill));
    }
    chart
        .draw_series(LineSeries::new([(base, 0.0), (base, n as f64)], BLACK))
        .map_err(err)?;
    if bars.series.is_empty() {
        return Ok(());
    }
    legend(&mut chart, fig)
}

#[allow(clippy::too_many_arguments)]
fn draw<'a, X, FX, Y, FY>(
    root: &Area<'a>,
    fig: &Figure,
    make_x: FX,
    (x0, x1): (f64, f64),
    make_y: FY,
    (y0, y1): (f64, f64),
    y_fmt: &dyn Fn(&f64) -> String,
) -> Result<(), String>
where
    FX: Fn(f64, f64) -> X,
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    FY: Fn(f64, f64) -> Y,
    Y: AsRangedCoord<Value = f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let mut builder = ChartBuilder::on(root);
    if !fig.title.is_empty() {
        builder.caption(&fig.title, ("sans-serif", 20));
    }
    builder
        .margin(14)
        .x_label_area_size(50)
        .y_label_area_size(78);
    if fig.secondary.is_some() {
        builder.right_y_label_area_size(86);
    }
    let mut chart = builder
        .build_cartesian_2d::<X::CoordDescType, Y::CoordDescType>(
            make_x(x0, x1).into(),
            make_y(y0, y1).into(),
        )
        .map_err(err)?;
    // Tick text at 0 for values that are 0 up to rounding of the axis steps.
    let (x_tiny, y_tiny) = (1e-9 * x0.abs().max(x1.abs()), 1e-9 * y0.abs().max(y1.abs()));
    let x_fmt = |v: &f64| tick(if v.abs() < x_tiny { 0.0 } else { *v });
    let y_zero = |v: &f64| y_fmt(if v.abs() < y_tiny { &0.0 } else { v });
    // The mesh of a chart with a secondary axis is drawn on the dual chart (the
    // primary chart's mesh would also label the right-hand axis).
    match &fig.secondary {
        None => {
            draw_mesh(&mut chart, fig, &x_fmt, &y_zero)?;
            series(&mut chart, fig, (y0, y1))
        }
        Some((label, factor)) => {
            let mut chart =
                chart.set_secondary_coord(make_x(x0, x1), make_y(y0 * factor, y1 * factor));
            draw_mesh(&mut chart, fig, &x_fmt, &y_zero)?;
            chart
                .configure_secondary_axes()
                .y_desc(label)
                .y_label_formatter(y_fmt)
                .label_style(("sans-serif", 14))
                .axis_desc_style(("sans-serif", 16))
                .draw()
                .map_err(err)?;
            series(&mut chart, fig, (y0, y1))
        }
    }
}

/// The house style of a chart's mesh: tick and axis-title text, grid greys.
fn house_style<'a, 'b, 'm, X: Ranged, Y: Ranged, DB: DrawingBackend>(
    mesh: &'m mut MeshStyle<'a, 'b, X, Y, DB>,
) -> &'m mut MeshStyle<'a, 'b, X, Y, DB> {
    mesh.label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(205, 205, 205))
}

/// The mesh of a line chart (on the primary axes of a dual one): `fig`'s axis
/// titles, ticks written by `x_fmt` and `y_fmt`.
fn draw_mesh<'a, XC, YC>(
    chart: &mut ChartContext<'a, SVGBackend<'a>, Cartesian2d<XC, YC>>,
    fig: &Figure,
    x_fmt: &dyn Fn(&f64) -> String,
    y_fmt: &dyn Fn(&f64) -> String,
) -> Result<(), String>
where
    XC: Ranged<ValueType = f64> + ValueFormatter<f64>,
    YC: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(&fig.x_label)
        .y_desc(&fig.y_label)
        .x_label_formatter(x_fmt)
        .y_label_formatter(y_fmt);
    house_style(&mut mesh).draw().map_err(err)
}

fn series<'a, XC, YC>(
    chart: &mut ChartContext<'a, SVGBackend<'a>, Cartesian2d<XC, YC>>,
    fig: &Figure,
    (y0, y1): (f64, f64),
) -> Result<(), String>
where
    XC: Ranged<ValueType = f64>,
    YC: Ranged<ValueType = f64>,
{
    for b in &fig.bands {
        let fill = b.color.mix(0.16).filled();
        let mut first = true;
        for &(lo, hi) in &b.intervals {
            let s = chart
                .draw_series(std::iter::once(Rectangle::new([(lo, y0), (hi, y1)], fill)))
                .map_err(err)?;
            if first {
                s.label(&b.label)
                    .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 22, y + 6)], fill));
                first = false;
            }
        }
    }
    for m in &fig.markers {
        let style = ShapeStyle::from(m.color).stroke_width(1);
        let mut first = true;
        for &x in &m.xs {
            let s = chart
                .draw_series(DashedLineSeries::new(vec![(x, y0), (x, y1)], 4, 4, style))
                .map_err(err)?;
            if first {
                s.label(&m.label).legend(move |(x, y)| {
                    DashedPathElement::new(vec![(x, y), (x + 22, y)], 4, 3, style)
                });
                first = false;
            }
        }
    }
    for l in &fig.lines {
        let style = ShapeStyle::from(l.color).stroke_width(l.width);
        let segs = segments(&l.points, fig.y_scale, fig.x_log);
        let (dash, gap) = match l.dash {
            Dash::Solid => (0, 0),
            Dash::Dashed => (8, 5),
            Dash::Dotted => (2, 4),
            Dash::LongDash => (16, 5),
        };
        let mut labelled = false;
        for seg in segs {
            let anno = if dash == 0 {
                chart
                    .draw_series(LineSeries::new(seg, style))
                    .map_err(err)?
            } else {
                chart
                    .draw_series(DashedLineSeries::new(seg, dash, gap, style))
                    .map_err(err)?
            };
            if !labelled {
                anno.label(&l.label).legend(move |(x, y)| {
                    if dash == 0 {
                        DashedPathElement::new(vec![(x, y), (x + 22, y)], 22, 0, style)
                    } else {
                        DashedPathElement::new(vec![(x, y), (x + 22, y)], dash.min(6), gap, style)
                    }
                });
                labelled = true;
            }
        }
    }
    for p in &fig.points {
        let style = p.color.filled();
        let r = p.radius;
        let shown = p
            .points
            .iter()
            .filter(|&&(x, y)| visible_x(x, fig.x_log) && visible(Some(y), fig.y_scale).is_some());
        let s = chart
            .draw_series(shown.map(|&xy| Circle::new(xy, r, style)))
            .map_err(err)?;
        if !p.label.is_empty() {
            s.label(&p.label)
                .legend(move |(x, y)| Circle::new((x + 11, y), r, style));
        }
    }
    let labelled = !(fig.lines.is_empty() && fig.bands.is_empty() && fig.markers.is_empty())
        || fig.points.iter().any(|p| !p.label.is_empty());
    if !labelled {
        return Ok(());
    }
    legend(chart, fig)
}

// ---------------------------------------------------------------------------
// The paper's figures
// ---------------------------------------------------------------------------

/// Frequency axis title.
pub const FREQ: &str = "Frequency (Hz)";

/// The legend box every figure draws (one style for the line charts and the bars).
fn legend<'a, XC: Ranged, YC: Ranged>(
    chart: &mut ChartContext<'a, SVGBackend<'a>, Cartesian2d<XC, YC>>,
    fig: &Figure,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .position(fig.legend.clone())
        .background_style(WHITE.mix(0.88))
        .border_style(RGBColor(160, 160, 160))
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(err)
}

fn line(label: &str, points: Vec<(f64, Option<f64>)>, color: RGBColor, dash: Dash) -> Line {
    Line {
        label: label.into(),
        points,
        color,
        dash,
        width: 2,
    }
}

fn pts(rows: &[Sample], f: impl Fn(&Sample) -> Option<f64>) -> Vec<(f64, Option<f64>)> {
    rows.iter().map(|r| (r.freq_hz, f(r))).collect()
}

/// A curve of one strategy over a sweep: legend, the strategy's measures at a row,
/// colour, stroke, width (px).
type Curve<'a> = (
    &'a str,
    fn(&Sample) -> Option<&Measures>,
    RGBColor,
    Dash,
    u32,
);

/// Pushes one line per curve, the quantity `of` of that curve's strategy at every row.
fn push_curves(
    f: &mut Figure,
    rows: &[Sample],
    of: impl Fn(&Measures) -> Option<f64>,
    curves: &[Curve],
) {
    for &(label, strategy, color, dash, width) in curves {
        f.lines.push(Line {
            width,
            ..line(label, pts(rows, |r| strategy(r).and_then(&of)), color, dash)
        });
    }
}

fn x_range(rows: &[Sample]) -> Option<(f64, f64)> {
    let lo = rows.first()?.freq_hz;
    let hi = rows.last()?.freq_hz;
    (hi > lo).then_some((lo.min(0.0_f64.max(lo)), hi))
}

/// Figs. 6-8: control-voltage amplitude (left axis) and electric field `|V|/h_c`
/// (right axis) of patch 1, the paper's rule and the true maximum.
pub fn voltage(title: &str, rows: &[Sample], piezo_thickness: f64) -> Figure {
    let mut f = Figure::new(
        title,
        FREQ,
        "Control voltage amplitude |V| (V)",
        YScale::Log,
    );
    f.x_range = x_range(rows);
    f.secondary = Some(("Electric field |V|/h_c (V/m)".into(), 1.0 / piezo_thickness));
    push_curves(
        &mut f,
        rows,
        |s| s.voltages.first().map(|v| v.abs),
        &[
            (
                "paper's rule (smaller root of Eq. 23)",
                Sample::paper,
                colors::PAPER,
                Dash::Solid,
                2,
            ),
            (
                "true maximum of the loss factor",
                Sample::max,
                colors::MAX,
                Dash::Dashed,
                2,
            ),
        ],
    );
    f.legend = LegendPosition::LowerLeft;
    f
}

/// Figs. 9-11: loss factor, active (paper's rule, true maximum) against passive.
pub fn loss_factor(title: &str, rows: &[Sample]) -> Figure {
    let mut f = Figure::new(title, FREQ, "Loss factor eta (-)", YScale::Log);
    f.x_range = x_range(rows);
    push_curves(
        &mut f,
        rows,
        |s| Some(s.loss_factor),
        &[
            (
                "passive (V = 0)",
                Sample::passive,
                colors::PASSIVE,
                Dash::Dashed,
                2,
            ),
            (
                "active, paper's rule",
                Sample::paper,
                colors::PAPER,
                Dash::Solid,
                2,
            ),
            (
                "active, true maximum",
                Sample::max,
                colors::MAX,
                Dash::Dotted,
                2,
            ),
        ],
    );
    f.legend = LegendPosition::LowerRight;
    f
}

/// Whether the paper's root is the maximum (`Some(true)`), the minimum
/// (`Some(false)`) of the critical loss factors, or unknown, at one row.
pub fn paper_is_max(r: &Sample) -> Option<bool> {
    let p = r.paper()?.loss_factor;
    let m = r.max()?.loss_factor;
    (p.is_finite() && m.is_finite()).then_some(p >= m * (1.0 - 1e-6))
}

/// Contiguous frequency intervals where `pred` holds (each row covers half a step on
/// either side).
pub fn intervals(rows: &[Sample], pred: impl Fn(&Sample) -> bool) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    let n = rows.len();
    let mut i = 0;
    while i < n {
        if !pred(&rows[i]) {
            i += 1;
            continue;
        }
        let start = i;
        while i + 1 < n && pred(&rows[i + 1]) {
            i += 1;
        }
        let lo = if start > 0 {
            0.5 * (rows[start - 1].freq_hz + rows[start].freq_hz)
        } else {
            rows[start].freq_hz
        };
        let hi = if i + 1 < n {
            0.5 * (rows[i].freq_hz + rows[i + 1].freq_hz)
        } else {
            rows[i].freq_hz
        };
        out.push((lo, hi));
        i += 1;
    }
    out
}

/// The figure the paper lacks: its root rule against the true maximum loss factor,
/// with the bands where the paper's root is the maximum and where it is the minimum.
pub fn paper_vs_max(title: &str, rows: &[Sample]) -> Figure {
    let mut f = Figure::new(title, FREQ, "Loss factor eta (-)", YScale::Log);
    f.x_range = x_range(rows);
    f.bands.push(Bands {
        label: "paper's root is the maximum".into(),
        intervals: intervals(rows, |r| paper_is_max(r) == Some(true)),
        color: colors::BAND_MAX,
    });
    f.bands.push(Bands {
        label: "paper's root is the minimum".into(),
        intervals: intervals(rows, |r| paper_is_max(r) == Some(false)),
        color: colors::BAND_MIN,
    });
    push_curves(
        &mut f,
        rows,
        |s| Some(s.loss_factor),
        &[
            (
                "passive (V = 0)",
                Sample::passive,
                colors::BARE,
                Dash::Dashed,
                1,
            ),
            (
                "paper's rule (smaller |V|)",
                Sample::paper,
                colors::PAPER,
                Dash::Solid,
                2,
            ),
            ("true maximum", Sample::max, colors::MAX, Dash::Dashed, 2),
        ],
    );
    f.legend = LegendPosition::LowerRight;
    f
}

/// Figs. 13-15: host kinetic energy, bare / passive / active (paper's rule and maximum).
pub fn kinetic_energy(title: &str, rows: &[Sample]) -> Figure {
    response(
        title,
        rows,
        "Kinetic energy (dB re 1e-12 J)",
        |r| r.bare.map(|b| b.kinetic_energy_db),
        |s| Some(s.kinetic_energy_db),
    )
}

/// Figs. 16-18: radiated sound power, bare / passive / active (paper's rule and maximum).
pub fn sound_power(title: &str, rows: &[Sample]) -> Figure {
    response(
        title,
        rows,
        "Sound power (dB re 1e-12 W)",
        |r| r.bare.and_then(|b| b.sound_power_db),
        |s| s.sound_power_db,
    )
}

fn response(
    title: &str,
    rows: &[Sample],
    y_label: &str,
    bare: impl Fn(&Sample) -> Option<f64>,
    of: impl Fn(&Measures) -> Option<f64>,
) -> Figure {
    let mut f = Figure::new(title, FREQ, y_label, YScale::Linear);
    f.x_range = x_range(rows);
    f.lines.push(line(
        "no damping (bare beam, eta_b = 1e-3)",
        pts(rows, bare),
        colors::BARE,
        Dash::LongDash,
    ));
    push_curves(
        &mut f,
        rows,
        of,
        &[
            (
                "passive damping (V = 0)",
                Sample::passive,
                colors::PASSIVE,
                Dash::Solid,
                2,
            ),
            (
                "active damping, paper's rule",
                Sample::paper,
                colors::PAPER,
                Dash::Dashed,
                2,
            ),
            (
                "active damping, true maximum",
                Sample::max,
                colors::MAX,
                Dash::Solid,
                1,
            ),
        ],
    );
    f.legend = LegendPosition::UpperRight;
    f
}

/// Fig. 12: real part of `d^2 eta / dV* dV` at the paper's voltage, one curve per beam.
pub fn second_variation(title: &str, beams: &[(&str, &[Sample])]) -> Figure {
    let all: Vec<f64> = beams
        .iter()
        .flat_map(|(_, rows)| rows.iter())
        .filter_map(|r| r.paper().and_then(|s| s.second_variation_re))
        .filter(|x| x.is_finite() && *x != 0.0)
        .map(f64::abs)
        .collect();
    let threshold = threshold_for(&all);
    let mut f = Figure::new(
        title,
        FREQ,
        "Re d2eta/dV*dV at the paper's voltage (1/V^2), signed log",
        YScale::SymLog { threshold },
    );
    let palette = [colors::PAPER, colors::PASSIVE, colors::MAX, colors::OTHER];
    let dashes = [Dash::Solid, Dash::Dashed, Dash::LongDash, Dash::Dotted];
    for (i, (name, rows)) in beams.iter().enumerate() {
        f.x_range = x_range(rows).or(f.x_range);
        f.lines.push(Line {
            width: 2,
            ..line(
                name,
                pts(rows, |r| r.paper().and_then(|s| s.second_variation_re)),
                palette[i % palette.len()],
                dashes[i % dashes.len()],
            )
        });
    }
    f.legend = LegendPosition::UpperRight;
    f
}

/// Linear half-width of a signed-log axis: a power of ten near the 5th percentile.
fn threshold_for(abs_values: &[f64]) -> f64 {
    if abs_values.is_empty() {
        return 1.0;
    }
    let mut v = abs_values.to_vec();
    v.sort_by(f64::total_cmp);
    let p = v[v.len() / 20].max(f64::MIN_POSITIVE);
    10f64.powf(p.log10().floor())
}

/// Fig. 5: displacement per volt at `xi` (magnitude), with the paper's model and
/// experimental natural frequencies as markers.
pub fn frf(title: &str, rows: &[FrfSample], xi: f64, markers: Vec<Marker>) -> Figure {
    let mut f = Figure::new(
        title,
        FREQ,
        &format!("Displacement per volt |w(xi = {xi})/V| (m/V)"),
        YScale::Log,
    );
    let lo = rows.first().map_or(0.0, |r| r.freq_hz);
    let hi = rows.last().map_or(1.0, |r| r.freq_hz);
    f.x_range = Some((lo.min(0.0_f64.max(lo)), hi));
    f.lines.push(line(
        "acld, 1 V on the patch, no pressure",
        rows.iter().map(|r| (r.freq_hz, r.per_volt_abs)).collect(),
        colors::PAPER,
        Dash::Solid,
    ));
    f.markers = markers;
    f.legend = LegendPosition::UpperRight;
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_read_well() {
        assert_eq!(tick(0.001), "0.001");
        assert_eq!(tick(100.0), "100");
        assert_eq!(tick(1e-6), "1e-6");
        assert_eq!(tick(2.5e7), "2.5e7");
    }

    #[test]
    fn symlog_round_trips() {
        for y in [-1e3, -1.0, 0.0, 0.5, 42.0] {
            assert!((symlog_inv(symlog(y, 0.1), 0.1) - y).abs() < 1e-9 * y.abs().max(1.0));
        }
    }

    #[test]
    fn gaps_split_segments() {
        let p = vec![
            (1.0, Some(1.0)),
            (2.0, None),
            (3.0, Some(-1.0)),
            (4.0, Some(2.0)),
        ];
        assert_eq!(segments(&p, YScale::Log, false).len(), 2);
        assert_eq!(segments(&p, YScale::Linear, false).len(), 2);
        // On a log x axis the point at x <= 0 is a gap too.
        let q = vec![(-1.0, Some(1.0)), (1.0, Some(1.0)), (2.0, Some(2.0))];
        assert_eq!(
            segments(&q, YScale::Linear, true),
            vec![vec![(1.0, 1.0), (2.0, 2.0)]]
        );
    }

    /// Two panels on log-log axes, a curve and labelled dots: every axis title, the
    /// caption and both legend entries reach the SVG; a dot at x <= 0 is dropped
    /// from the ranges (else the log axis would fail).
    #[test]
    fn stacks_panels_with_log_x_and_dots() {
        let panel = |y_label: &str| {
            let mut f = Figure::new("", "f (Hz)", y_label, YScale::Log);
            f.x_log = true;
            f.lines.push(line(
                "model",
                vec![(1.0, Some(1.0)), (100.0, Some(10.0))],
                colors::PASSIVE,
                Dash::Solid,
            ));
            f.points.push(Points {
                label: "data".into(),
                points: vec![(-5.0, 3.0), (10.0, 3.0)],
                color: colors::PAPER,
                radius: 3,
            });
            f
        };
        let svg =
            render_stack("caption", (960, 760), &[panel("G' (Pa)"), panel("eta (-)")]).unwrap();
        for text in [
            "caption",
            "f (Hz)",
            "G&apos; (Pa)",
            "eta (-)",
            "model",
            "data",
        ] {
            assert!(
                svg.contains(text) || svg.contains(&text.replace("&apos;", "'")),
                "{text}"
            );
        }
        // Per panel: the dot at x = 10 and its legend entry.
        assert_eq!(svg.matches("<circle").count(), 4);
        assert!(render_stack("none", (100, 100), &[]).is_err());
    }

    /// The `(x, width)` of every filled `<rect>` of colour `hex` in `svg`.
    fn rects(svg: &str, hex: &str) -> Vec<(f64, f64)> {
        let attr = |el: &str, name: &str| -> f64 {
            let key = format!(" {name}=\"");
            let at = el.find(&key).unwrap() + key.len();
            el[at..].split('"').next().unwrap().parse().unwrap()
        };
        svg.split("<rect")
            .skip(1)
            .map(|el| el.split("/>").next().unwrap())
            .filter(|el| el.contains(&format!("fill=\"{hex}\"")))
            .map(|el| (attr(el, "x"), attr(el, "width")))
            .collect()
    }

    /// A horizontal bar chart: the bars' pixel extents in the SVG are the numbers
    /// given, on one linear scale (a bar of value v spans |v - base| * px per unit
    /// from the base's pixel, left or right by the sign), a missing value draws no
    /// bar, and every category label reaches the SVG.
    #[test]
    fn hbars_extents_match_the_values() {
        let mut f = Figure::new("bars", "change (%)", "", YScale::Linear);
        f.x_range = Some((-5.0, 5.0));
        let (low, high) = (RGBColor(31, 119, 180), RGBColor(214, 39, 40));
        f.hbars = Some(HBars {
            categories: vec!["first.input".into(), "second".into(), "third_one".into()],
            base: 1.0,
            series: vec![
                BarSeries {
                    label: "low".into(),
                    values: vec![Some(-3.0), Some(0.0), None],
                    color: low,
                },
                BarSeries {
                    label: "high".into(),
                    values: vec![Some(4.5), Some(2.0), Some(1.5)],
                    color: high,
                },
            ],
        });
        let svg = render(&f).unwrap();
        for text in [
            "first.input",
            "second",
            "third_one",
            "change (%)",
            "low",
            "high",
        ] {
            assert!(svg.contains(text), "{text}");
        }
        // The last rect of each colour is its legend swatch (22 px wide).
        let (mut l, mut h) = (rects(&svg, "#1F77B4"), rects(&svg, "#D62728"));
        assert_eq!((l.len(), h.len()), (2 + 1, 3 + 1), "{l:?} {h:?}");
        assert_eq!((l.pop().unwrap().1, h.pop().unwrap().1), (22.0, 22.0));
        // The high bars all start at the base's pixel; px per unit from the widest.
        let base_px = h[0].0;
        assert!(h.iter().all(|r| (r.0 - base_px).abs() <= 1.0), "{h:?}");
        let per_unit = h[0].1 / 3.5;
        for (r, v) in h.iter().zip([4.5, 2.0, 1.5]) {
            assert!((r.1 - (v - 1.0) * per_unit).abs() <= 1.5, "{r:?} vs {v}");
        }
        // The low bar of -3 ends at the base, 4 units wide to the left; the low bar
        // of 0 ends at the base, 1 unit wide.
        for (r, v) in l.iter().zip([-3.0, 0.0]) {
            assert!((r.0 + r.1 - base_px).abs() <= 1.0, "{l:?}");
            assert!((r.1 - (1.0 - v) * per_unit).abs() <= 1.5, "{r:?} vs {v}");
        }
        // The x range is 10 units over the plot's width (well inside the 960 px).
        assert!(per_unit * 10.0 > 500.0 && per_unit * 10.0 < SIZE.0 as f64);
        // The range without x_range: symmetric about the base, 10% to spare.
        let bars = f.hbars.as_ref().unwrap();
        assert_eq!(bars.x_range(), (1.0 - 1.1 * 4.0, 1.0 + 1.1 * 4.0));
    }

    #[test]
    fn renders_svg_with_labels() {
        let mut f = Figure::new("t", FREQ, "y (V)", YScale::Log);
        f.lines.push(line(
            "a",
            vec![(1.0, Some(1.0)), (2.0, Some(10.0))],
            colors::PAPER,
            Dash::Dashed,
        ));
        let svg = render(&f).unwrap();
        assert!(svg.starts_with("<svg"));
        assert!(svg.contains("Frequency (Hz)"));
        assert!(svg.contains("y (V)"));
    }
}
