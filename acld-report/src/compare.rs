//! Strategy comparison for `acld reproduce`: band-integrated kinetic energy and
//! sound power per strategy in each mode band, in IEC 1/3-octave bands and over
//! the whole sweep; winners and their voltages; figures and a markdown section.
//!
//! A band level is the band average of the linear quantity (J or W), by the
//! trapezoid rule over the sweep's rows inside the band, in dB:
//! `10 log10( (1/(f2-f1)) int_f1^f2 X(f) df / X_ref )`. 1/3-octave bands are the
//! base-10 ones (`f_c = 1000 * 10^(k/10)`, edges `f_c * 10^(+-1/20)`), labelled by
//! their IEC nominal centres; a band is kept when its centre lies in the sweep, and
//! is integrated over its part inside the sweep.

#![allow(clippy::type_complexity)]

use crate::data::Sample;
use crate::plots::{colors, Dash, Figure, Line, YScale, FREQ};
use serde::Serialize;

/// The strategies compared, with their legend names and colours.
pub const COMPARED: [(&str, &str); 4] = [
    ("passive", "passive (V = 0)"),
    ("max", "maximum loss factor (true maximum)"),
    ("min_ke", "minimum kinetic energy"),
    ("min_power", "minimum sound power"),
];

/// The measure integrated over a band.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Measure {
    /// Host kinetic energy (dB re 1e-12 J).
    KineticEnergy,
    /// Radiated sound power (dB re 1e-12 W).
    SoundPower,
}

fn value_db(r: &Sample, key: &str, m: Measure) -> Option<f64> {
    let s = r.strategy(key)?;
    match m {
        Measure::KineticEnergy => Some(s.kinetic_energy_db),
        Measure::SoundPower => s.sound_power_db,
    }
}

/// Band level (dB) of strategy `key` over `[lo, hi]`, or `None` when a row inside
/// has no value (the strategy failed there) or no row is inside.
pub fn band_level(rows: &[Sample], key: &str, m: Measure, lo: f64, hi: f64) -> Option<f64> {
    let inside: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.freq_hz >= lo && r.freq_hz <= hi)
        .map(|r| value_db(r, key, m).map(|db| (r.freq_hz, 10f64.powf(db / 10.0))))
        .collect::<Option<Vec<_>>>()?;
    match inside.len() {
        0 => None,
        1 => Some(10.0 * inside[0].1.log10()),
        _ => {
            let mut s = 0.0;
            for w in inside.windows(2) {
                s += 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0);
            }
            let width = inside[inside.len() - 1].0 - inside[0].0;
            Some(10.0 * (s / width).log10())
        }
    }
}

/// Largest `|V_k|` of strategy `key` over rows in `[lo, hi]`.
pub fn peak_voltage(rows: &[Sample], key: &str, lo: f64, hi: f64) -> Option<f64> {
    rows.iter()
        .filter(|r| r.freq_hz >= lo && r.freq_hz <= hi)
        .filter_map(|r| r.strategy(key))
        .flat_map(|s| s.voltages.iter().map(|v| v.abs))
        .fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x))))
}

/// IEC nominal 1/3-octave centre for band index `k` (`f_c = 1000 * 10^(k/10)`).
fn nominal(fc: f64) -> f64 {
    const MANT: [f64; 10] = [1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0];
    let e = fc.log10().floor();
    let m = fc / 10f64.powf(e);
    let best = MANT
        .iter()
        .chain(std::iter::once(&10.0))
        .min_by(|a, b| (*a - m).abs().total_cmp(&(*b - m).abs()))
        .unwrap();
    best * 10f64.powf(e)
}

/// 1/3-octave bands `(nominal centre, lower edge, upper edge)` clipped to the sweep.
pub fn third_octave_bands(from_hz: f64, to_hz: f64) -> Vec<(f64, f64, f64)> {
    let mut out = Vec::new();
    for k in -40..=40 {
        let fc = 1000.0 * 10f64.powf(k as f64 / 10.0);
        if fc < from_hz || fc > to_hz {
            continue;
        }
        let lo = (fc * 10f64.powf(-0.05)).max(from_hz);
        let hi = (fc * 10f64.powf(0.05)).min(to_hz);
        out.push((nominal(fc), lo, hi));
    }
    out
}

/// One band's levels per strategy.
#[derive(Clone, Debug, Serialize)]
pub struct BandComparison {
    /// Label: "mode 1" or "31.5 Hz" or "all".
    pub label: String,
    /// Band edges (Hz).
    pub band_hz: (f64, f64),
    /// `(strategy, KE dB, SWL dB, peak |V|)`, in [`COMPARED`] order.
    pub levels: Vec<(String, Option<f64>, Option<f64>, Option<f64>)>,
    /// Strategy with the lowest band KE.
    pub ke_winner: Option<String>,
    /// Strategy with the lowest band sound power.
    pub swl_winner: Option<String>,
}

fn compare(rows: &[Sample], label: String, lo: f64, hi: f64) -> BandComparison {
    let levels: Vec<_> = COMPARED
        .iter()
        .map(|(k, _)| {
            (
                k.to_string(),
                band_level(rows, k, Measure::KineticEnergy, lo, hi),
                band_level(rows, k, Measure::SoundPower, lo, hi),
                peak_voltage(rows, k, lo, hi),
            )
        })
        .collect();
    let win = |pick: fn(&(String, Option<f64>, Option<f64>, Option<f64>)) -> Option<f64>| {
        levels
            .iter()
            .filter_map(|l| pick(l).map(|x| (l.0.clone(), x)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|x| x.0)
    };
    BandComparison {
        label,
        band_hz: (lo, hi),
        ke_winner: win(|l| l.1),
        swl_winner: win(|l| l.2),
        levels,
    }
}

/// One beam's comparison.
#[derive(Clone, Debug, Serialize)]
pub struct BeamComparison {
    /// Scenario name.
    pub scenario: String,
    /// Voltage limit used (`None`: unlimited, as the paper).
    pub max_voltage: Option<f64>,
    /// Per mode band.
    pub modes: Vec<BandComparison>,
    /// Per 1/3-octave band.
    pub third_octaves: Vec<BandComparison>,
    /// The whole sweep.
    pub broadband: BandComparison,
}

/// The comparison of one beam's sweep.
pub fn beam(
    scenario: &str,
    rows: &[Sample],
    mode_bands: &[(usize, f64, (f64, f64))],
    max_voltage: Option<f64>,
) -> BeamComparison {
    let (from, to) = (
        rows.first().map_or(0.0, |r| r.freq_hz),
        rows.last().map_or(0.0, |r| r.freq_hz),
    );
    BeamComparison {
        scenario: scenario.into(),
        max_voltage,
        modes: mode_bands
            .iter()
            .map(|(m, f, (lo, hi))| compare(rows, format!("mode {m} ({f:.1} Hz)"), *lo, *hi))
            .collect(),
        third_octaves: third_octave_bands(from, to)
            .into_iter()
            .map(|(c, lo, hi)| compare(rows, format!("{c} Hz"), lo, hi))
            .filter(|b| b.levels.iter().any(|l| l.1.is_some()))
            .collect(),
        broadband: compare(rows, format!("all ({from}-{to} Hz)"), from, to),
    }
}

const STYLE: [(plotters::style::RGBColor, Dash); 4] = [
    (colors::PASSIVE, Dash::Solid),
    (colors::MAX, Dash::Solid),
    (colors::PAPER, Dash::Dashed),
    (colors::OTHER, Dash::Dotted),
];

/// KE or sound power against frequency, one curve per compared strategy.
pub fn spectrum_figure(title: &str, rows: &[Sample], m: Measure) -> Figure {
    let y = match m {
        Measure::KineticEnergy => "Kinetic energy (dB re 1e-12 J)",
        Measure::SoundPower => "Sound power (dB re 1e-12 W)",
    };
    let mut f = Figure::new(title, FREQ, y, YScale::Linear);
    for ((k, label), (color, dash)) in COMPARED.iter().zip(STYLE) {
        f.lines.push(Line {
            label: label.to_string(),
            points: rows
                .iter()
                .map(|r| (r.freq_hz, value_db(r, k, m)))
                .collect(),
            color,
            dash,
            width: 1,
        });
    }
    legend_headroom(&mut f);
    f
}

/// A y range with room above the curves for the upper-right legend of four
/// entries (without it the legend hid the curves that run flat near the top, as
/// the sound power does above the modes).
fn legend_headroom(f: &mut Figure) {
    let ys = f
        .lines
        .iter()
        .flat_map(|l| l.points.iter().filter_map(|p| p.1));
    let (lo, hi) = ys
        .filter(|y| y.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
            (a.min(y), b.max(y))
        });
    if lo < hi {
        let span = hi - lo;
        f.y_range = Some((lo - 0.04 * span, hi + 0.3 * span));
    }
}

/// 1/3-octave band levels per strategy (points at the nominal centres).
pub fn third_octave_figure(title: &str, c: &BeamComparison, m: Measure) -> Figure {
    let y = match m {
        Measure::KineticEnergy => "1/3-octave band kinetic energy (dB re 1e-12 J)",
        Measure::SoundPower => "1/3-octave band sound power (dB re 1e-12 W)",
    };
    let mut f = Figure::new(title, "1/3-octave band centre (Hz)", y, YScale::Linear);
    // The bands are equal steps of log f: a log axis spaces them evenly.
    f.x_log = true;
    for (i, ((_, label), (color, dash))) in COMPARED.iter().zip(STYLE).enumerate() {
        f.lines.push(Line {
            label: label.to_string(),
            points: c
                .third_octaves
                .iter()
                .map(|b| {
                    let centre = b
                        .label
                        .trim_end_matches(" Hz")
                        .parse()
                        .unwrap_or(b.band_hz.0);
                    let l = &b.levels[i];
                    (
                        centre,
                        if m == Measure::KineticEnergy {
                            l.1
                        } else {
                            l.2
                        },
                    )
                })
                .collect(),
            color,
            dash,
            width: 2,
        });
    }
    legend_headroom(&mut f);
    f
}

fn db(x: Option<f64>) -> String {
    x.map_or("-".into(), |x| format!("{x:.1}"))
}

fn table(s: &mut String, bands: &[BandComparison]) {
    use std::fmt::Write as _;
    let _ = writeln!(
        s,
        "| band | KE passive / max / min-KE / min-power (dB) | SWL passive / max / min-KE / min-power (dB) | KE winner | SWL winner | peak \\|V\\| max / min-KE / min-power (V) |\n|---|---|---|---|---|---|"
    );
    for b in bands {
        let ke: Vec<String> = b.levels.iter().map(|l| db(l.1)).collect();
        let sw: Vec<String> = b.levels.iter().map(|l| db(l.2)).collect();
        let v: Vec<String> = b.levels[1..]
            .iter()
            .map(|l| l.3.map_or("-".into(), |x| format!("{x:.3}")))
            .collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} |",
            b.label,
            ke.join(" / "),
            sw.join(" / "),
            b.ke_winner.as_deref().unwrap_or("-"),
            b.swl_winner.as_deref().unwrap_or("-"),
            v.join(" / ")
        );
    }
    s.push('\n');
}

/// The report section: per beam, mode-band table, 1/3-octave table, broadband
/// line and the figures (`figs[i]` are the paths of that beam's figures).
pub fn markdown(beams: &[(BeamComparison, Vec<String>)]) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "## Control strategies compared: loss factor against plain actuator\n"
    );
    let limits: Vec<String> = beams
        .iter()
        .filter_map(|(b, _)| b.max_voltage.map(|v| format!("{v} V")))
        .collect();
    let limit = if limits.is_empty() {
        "Voltage limit here: none (the same as the paper's maximum, so that the embedded scenarios are unchanged); \
         the peak voltages are listed so a limit can be judged, and `acld eval/sweep --max-voltage V --strategies max,min-ke,min-power` applies one. "
            .to_string()
    } else {
        format!(
            "Voltage limit here: {} on patch 1 (each strategy, the maximum loss factor included, under the scenario's limits). ",
            limits.join(", ")
        )
    };
    let _ = writeln!(
        s,
        "Besides the paper's maximum loss factor, `acld` computes at each frequency the voltage that minimizes the host's kinetic energy (`min-ke`) \
         and the radiated sound power (`min-power`): each is a convex quadratic `z^H Q z` of `z = [V, 1]`, minimized in closed form \
         (`V = -Q_VV^-1 Q_Vn`) or, with limits, as a convex QP with one second-order cone per patch (clarabel). \
         {limit}\
         Band levels are band averages of the linear quantity (trapezoid rule over the sweep), in dB.\n"
    );
    for (c, figs) in beams {
        let _ = writeln!(s, "### {}\n", c.scenario);
        for f in figs {
            let _ = writeln!(s, "![{f}]({f})\n");
        }
        let b = &c.broadband;
        let _ = writeln!(
            s,
            "Whole sweep ({:.1}-{:.1} Hz): KE {} dB (passive / max / min-KE / min-power), sound power {} dB; KE winner `{}`, sound-power winner `{}`.\n",
            b.band_hz.0,
            b.band_hz.1,
            b.levels.iter().map(|l| db(l.1)).collect::<Vec<_>>().join(" / "),
            b.levels.iter().map(|l| db(l.2)).collect::<Vec<_>>().join(" / "),
            b.ke_winner.as_deref().unwrap_or("-"),
            b.swl_winner.as_deref().unwrap_or("-"),
        );
        let _ = writeln!(s, "Mode bands:\n");
        table(&mut s, &c.modes);
        let _ = writeln!(s, "1/3-octave bands:\n");
        table(&mut s, &c.third_octaves);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::Measures;

    /// Curves that run flat at the top of the range (the sound power above the
    /// modes) leave the legend's corner free: the y range reaches at least a
    /// quarter of the data's span above the highest point, and includes the lowest.
    #[test]
    fn strategy_figures_leave_room_for_the_legend() {
        let m = |db: f64| Measures {
            voltages: vec![],
            electric_field_v_per_m: vec![],
            loss_factor: 0.01,
            kinetic_energy_db: db,
            sound_power_db: Some(db),
            second_variation_re: None,
        };
        let rows: Vec<Sample> = (1..=100)
            .map(|i| {
                let f = 10.0 * i as f64;
                // Low at the start, flat at the top afterwards.
                let db = if i < 10 {
                    -200.0 + 20.0 * i as f64
                } else {
                    15.0
                };
                Sample {
                    freq_hz: f,
                    strategies: COMPARED.iter().map(|(k, _)| (*k, m(db))).collect(),
                    bare: None,
                }
            })
            .collect();
        for measure in [Measure::KineticEnergy, Measure::SoundPower] {
            let f = spectrum_figure("t", &rows, measure);
            let (lo, hi) = f.y_range.expect("a y range");
            let span = 15.0 - (-180.0);
            assert!(lo <= -180.0 && hi >= 15.0 + 0.25 * span, "{lo} {hi}");
        }
    }
}
