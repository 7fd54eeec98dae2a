//! Loss factors over frequency and temperature: one sweep per temperature of a
//! scenario whose moduli carry a temperature shift (`wlf` or `arrhenius`), written
//! long-format (a `temperature [C]` column in front of the sweep's columns), with the
//! carpet figure (one passive and one maximum curve per temperature) and the band of
//! temperatures where the treatment still works.

use crate::evaluate::{Evaluator, EvaluatorOptions};
use crate::plots::{Dash, Figure, Line, YScale};
use crate::strategies::Objective;
use crate::sweep::{self, Row};
use acld_core::{Layout, Scenario};

/// Largest number of temperatures in a map.
pub const MAX_TEMPERATURES: usize = 1000;

/// Parses `A:B:STEP` (C): `A, A + STEP, ..` up to and including `B`; or one number.
pub fn parse_temperatures(text: &str) -> Result<Vec<f64>, String> {
    let bad = || {
        format!("invalid input: `--temperature` = {text}; allowed: a temperature in C, or FROM:TO:STEP in C with FROM <= TO and STEP > 0 (at most {MAX_TEMPERATURES} temperatures), e.g. 0:60:5")
    };
    let parts: Vec<&str> = text.split(':').map(str::trim).collect();
    let nums: Vec<f64> = parts
        .iter()
        .map(|p| p.parse::<f64>().map_err(|_| bad()))
        .collect::<Result<_, _>>()?;
    if nums.iter().any(|v| !v.is_finite()) {
        return Err(bad());
    }
    match nums[..] {
        [t] => Ok(vec![t]),
        [a, b, step] if a <= b && step > 0.0 => {
            let n = ((b - a) / step + 1e-9).floor() + 1.0;
            if n > MAX_TEMPERATURES as f64 {
                return Err(bad());
            }
            Ok((0..n as usize).map(|i| a + i as f64 * step).collect())
        }
        _ => Err(bad()),
    }
}

/// One temperature's sweep.
pub struct TemperatureSweep {
    /// Temperature of every viscoelastic layer (C).
    pub temperature_c: f64,
    /// The sweep at it.
    pub rows: Vec<Row>,
}

/// Sweeps `scenario` at each temperature (every patch at it); the first bad
/// temperature (e.g. beyond a WLF pole) is refused naming `--temperature`. With
/// `estimate`, every point carries its discretization error estimate, as `acld
/// sweep`'s do.
pub fn run(
    scenario: &Scenario,
    temperatures: &[f64],
    freqs: &[f64],
    options: &EvaluatorOptions,
    extras: &[Objective],
    estimate: bool,
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<TemperatureSweep>, String> {
    temperatures
        .iter()
        .map(|&t| {
            let layout = Layout::new(scenario.clone().with_temperature(t))
                .map_err(|e| format!("at --temperature {t}: {e}"))?;
            let mut ev = Evaluator::new(&layout, options.clone())?.with_strategies(extras)?;
            if estimate {
                ev = ev.with_estimate()?;
            }
            Ok(TemperatureSweep {
                temperature_c: t,
                rows: sweep::run_observed(&ev, freqs, tick),
            })
        })
        .collect()
}

/// The long-format CSV: `temperature [C]`, then the sweep's columns (the estimate's
/// too, empty where a point has none), one line per (temperature, frequency).
pub fn csv(map: &[TemperatureSweep], n_patches: usize, sound_power: bool) -> String {
    let all: Vec<Row> = map.iter().flat_map(|m| m.rows.iter().cloned()).collect();
    let extras = sweep::strategies_of(&all);
    let mut head = vec!["temperature [C]".to_string()];
    head.extend(sweep::csv_header_with(n_patches, sound_power, &extras));
    head.extend(sweep::estimate_header());
    let mut s = head.join(",");
    s.push('\n');
    for m in map {
        for r in &m.rows {
            let mut rec = sweep::csv_record_with(r, n_patches, sound_power, &extras);
            rec.extend(sweep::estimate_cells(r));
            s.push_str(&format!("{},{}\n", m.temperature_c, rec.join(",")));
        }
    }
    s
}

/// Per temperature: the band means and peaks of the passive and maximum loss
/// factors over the frequencies where both were solved.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TemperatureSummary {
    /// Temperature (C).
    pub temperature_c: f64,
    /// Mean passive loss factor over the band.
    pub passive_mean: f64,
    /// Mean maximum loss factor over the band.
    pub max_mean: f64,
    /// Largest passive loss factor.
    pub passive_peak: f64,
    /// Largest maximum loss factor.
    pub max_peak: f64,
}

/// [`TemperatureSummary`] of each temperature (none where no frequency was solved).
pub fn summary(map: &[TemperatureSweep]) -> Vec<TemperatureSummary> {
    map.iter()
        .filter_map(|m| {
            let pts: Vec<(f64, f64)> = m
                .rows
                .iter()
                .filter_map(|r| Some((r.passive()?.loss_factor, r.max()?.loss_factor)))
                .collect();
            if pts.is_empty() {
                return None;
            }
            let n = pts.len() as f64;
            Some(TemperatureSummary {
                temperature_c: m.temperature_c,
                passive_mean: pts.iter().map(|p| p.0).sum::<f64>() / n,
                max_mean: pts.iter().map(|p| p.1).sum::<f64>() / n,
                passive_peak: pts.iter().map(|p| p.0).fold(0.0, f64::max),
                max_peak: pts.iter().map(|p| p.1).fold(0.0, f64::max),
            })
        })
        .collect()
}

/// The temperatures (C) where the band-mean maximum loss factor is at least `share`
/// of its best over the map: the band where the treatment still works.
pub fn working_band(s: &[TemperatureSummary], share: f64) -> Option<(f64, f64)> {
    let best = s.iter().map(|t| t.max_mean).fold(0.0, f64::max);
    let ok: Vec<f64> = s
        .iter()
        .filter(|t| t.max_mean >= share * best)
        .map(|t| t.temperature_c)
        .collect();
    Some((*ok.first()?, *ok.last()?))
}

/// Most temperatures drawn in the carpet (evenly picked from the map, ends included).
pub const CARPET_CURVES: usize = 7;

/// The carpet: maximum (solid) and passive (dashed) loss factor against frequency,
/// one colour per temperature from blue (coldest) to red (hottest), at most
/// [`CARPET_CURVES`] temperatures (the CSV has all).
pub fn carpet(title: &str, map: &[TemperatureSweep]) -> Figure {
    let mut fig = Figure::new(title, crate::plots::FREQ, "Loss factor (-)", YScale::Log);
    let picked: Vec<&TemperatureSweep> = if map.len() <= CARPET_CURVES {
        map.iter().collect()
    } else {
        let last = map.len() - 1;
        let mut idx: Vec<usize> = (0..CARPET_CURVES)
            .map(|i| (i * last + (CARPET_CURVES - 1) / 2) / (CARPET_CURVES - 1))
            .collect();
        idx.dedup();
        idx.into_iter().map(|i| &map[i]).collect()
    };
    let n = picked.len().max(2) - 1;
    for (i, m) in picked.into_iter().enumerate() {
        let u = i as f64 / n as f64;
        let color = acld_report::plotters::style::RGBColor(
            (40.0 + 200.0 * u) as u8,
            (60.0 + 40.0 * (1.0 - (2.0 * u - 1.0).abs())) as u8,
            (230.0 - 200.0 * u) as u8,
        );
        let max: Vec<(f64, Option<f64>)> = m
            .rows
            .iter()
            .map(|r| (r.freq_hz, r.max().map(|x| x.loss_factor)))
            .collect();
        let passive: Vec<(f64, Option<f64>)> = m
            .rows
            .iter()
            .map(|r| (r.freq_hz, r.passive().map(|x| x.loss_factor)))
            .collect();
        fig.lines.push(Line {
            label: format!("{} C max", m.temperature_c),
            points: max,
            color,
            dash: Dash::Solid,
            width: 2,
        });
        fig.lines.push(Line {
            label: format!("{} C passive", m.temperature_c),
            points: passive,
            color,
            dash: Dash::Dashed,
            width: 1,
        });
    }
    // Headroom above the highest curve for the legend (upper right, one entry per
    // line), so that no curve runs under it.
    let ys = fig
        .lines
        .iter()
        .flat_map(|l| l.points.iter().filter_map(|p| p.1))
        .filter(|y| y.is_finite() && *y > 0.0);
    let (lo, hi) = ys.fold((f64::INFINITY, 0.0f64), |(a, b), y| (a.min(y), b.max(y)));
    if lo < hi {
        let decades = (hi / lo).log10();
        let f = ((18 * fig.lines.len() + 20) as f64 / 440.0).min(0.65);
        fig.y_range = Some((lo / 2.0, hi * 10f64.powf(f * decades / (1.0 - f))));
    }
    fig
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temperature_ranges() {
        assert_eq!(parse_temperatures("0:10:5").unwrap(), vec![0.0, 5.0, 10.0]);
        assert_eq!(parse_temperatures("-20").unwrap(), vec![-20.0]);
        for bad in ["10:0:5", "0:10:0", "a", "0:10", "0:1e9:1e-3", "nan"] {
            assert!(
                parse_temperatures(bad)
                    .unwrap_err()
                    .contains("--temperature"),
                "{bad}"
            );
        }
    }
}
