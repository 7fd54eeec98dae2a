//! The numbers of the report: per scenario the natural frequencies and, per mode
//! band, peak levels, reductions, the switched-on band and the control voltages;
//! the validation frequencies; and the claims table that sets them beside the paper.

use crate::data::{Measures, Sample};
use crate::paper::{EXPERIMENT_HZ, PAPER, PAPER_MODEL_HZ};
use crate::plots::paper_is_max;
use serde::Serialize;

/// The criterion of a "switched-on" band, in words (also written to summary.json).
pub const SWITCH_ON_CRITERION: &str = "the contiguous frequencies, inside the mode band and around the frequency of the largest ratio, where the strategy's loss factor is at least 2 times the passive one (for the paper's rule this is where its root is the maximum; the true maximum exceeds 2x passive almost everywhere, so its band is most of the mode band)";

/// The ratio of the switched-on criterion.
pub const SWITCH_ON_RATIO: f64 = 2.0;

/// Round to a sensible number of digits for JSON and tables.
fn r(x: f64, digits: i32) -> f64 {
    let p = 10f64.powi(digits);
    (x * p).round() / p
}

/// Rounds to 4 significant digits; `None` for a non-finite value.
pub fn sig(x: f64) -> Option<f64> {
    if !x.is_finite() {
        return None;
    }
    if x == 0.0 {
        return Some(0.0);
    }
    let d = 3 - x.abs().log10().floor() as i32;
    Some(r(x, d))
}

/// Peak levels of the four curves in a band (dB).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Levels {
    /// Bare beam.
    pub bare: Option<f64>,
    /// Passive.
    pub passive: Option<f64>,
    /// Active, paper's rule.
    pub paper: Option<f64>,
    /// Active, true maximum.
    pub max: Option<f64>,
}

/// Peak reductions in a band (dB; positive is a reduction).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Reductions {
    /// Bare peak minus passive peak.
    pub bare_to_passive: Option<f64>,
    /// Passive peak minus the paper's-rule peak.
    pub passive_to_paper: Option<f64>,
    /// Passive peak minus the true-maximum peak.
    pub passive_to_max: Option<f64>,
    /// Bare peak minus the paper's-rule peak.
    pub bare_to_paper: Option<f64>,
    /// Bare peak minus the true-maximum peak.
    pub bare_to_max: Option<f64>,
}

impl Reductions {
    fn of(l: &Levels) -> Reductions {
        let d = |a: Option<f64>, b: Option<f64>| Some(r(a? - b?, 2));
        Reductions {
            bare_to_passive: d(l.bare, l.passive),
            passive_to_paper: d(l.passive, l.paper),
            passive_to_max: d(l.passive, l.max),
            bare_to_paper: d(l.bare, l.paper),
            bare_to_max: d(l.bare, l.max),
        }
    }
}

/// A switched-on band: where a strategy's loss factor is at least 2x the passive one.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SwitchBand {
    /// First frequency of the band (Hz).
    pub from_hz: f64,
    /// Last frequency of the band (Hz).
    pub to_hz: f64,
    /// `to - from` (Hz).
    pub width_hz: f64,
    /// The strategy's |V| at the first frequency (V).
    pub voltage_at_start_v: Option<f64>,
    /// The strategy's |V| at the last frequency (V).
    pub voltage_at_end_v: Option<f64>,
    /// Smallest |V| in the band (V).
    pub voltage_min_v: Option<f64>,
    /// Largest |V| in the band (V).
    pub voltage_max_v: Option<f64>,
    /// Mean |V| over the band (V).
    pub voltage_mean_v: Option<f64>,
    /// Largest loss-factor ratio to passive in the band.
    pub peak_ratio: Option<f64>,
}

/// One mode band: around a natural frequency, halfway to its neighbours.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModeBand {
    /// Mode number (flexural modes, ascending).
    pub mode: usize,
    /// Natural frequency of the treated beam (Hz).
    pub natural_hz: f64,
    /// Band edges (Hz).
    pub band_hz: (f64, f64),
    /// Peak kinetic energy (dB re 1e-12 J).
    pub ke_peak_db: Levels,
    /// Peak reductions of kinetic energy (dB).
    pub ke_reduction_db: Reductions,
    /// Peak sound power (dB re 1e-12 W).
    pub swl_peak_db: Levels,
    /// Peak reductions of sound power (dB).
    pub swl_reduction_db: Reductions,
    /// Kinetic energy at the natural frequency (nearest grid point, dB re 1e-12 J).
    pub ke_at_natural_db: Levels,
    /// Sound power at the natural frequency (nearest grid point, dB re 1e-12 W).
    pub swl_at_natural_db: Levels,
    /// Largest loss factors in the band: passive, paper's rule, maximum.
    pub peak_loss_factor: Levels,
    /// The true maximum's switched-on band (max >= 2 x passive).
    pub switched_on_max: Option<SwitchBand>,
    /// The paper's rule's switched-on band (paper >= 2 x passive).
    pub switched_on_paper: Option<SwitchBand>,
    /// Share of the band's frequencies where the paper's root is the maximum.
    pub paper_root_is_max_share: Option<f64>,
}

/// One scenario's numbers.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScenarioSummary {
    /// Scenario name.
    pub name: String,
    /// Its description.
    pub description: String,
    /// Boundary condition.
    pub boundary: String,
    /// Patch extents in xi.
    pub patches: Vec<(f64, f64)>,
    /// Flexural natural frequencies of the treated beam (Hz).
    pub natural_frequencies_hz: Vec<f64>,
    /// Flexural natural frequencies of the bare beam (Hz).
    pub bare_natural_frequencies_hz: Vec<f64>,
    /// Damped modes of the passive treatment below the top of the sweep.
    pub damped_modes: Vec<acld_core::DampedMode>,
    /// Mode bands below the top of the sweep.
    pub modes: Vec<ModeBand>,
    /// Share of all frequencies where the paper's root is the maximum.
    pub paper_root_is_max_share: Option<f64>,
    /// Failures in the sweep, in words.
    pub failures: Option<String>,
    /// Files written for this scenario, relative to the output directory.
    pub files: Vec<String>,
}

/// The validation numbers (Section 3.1).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Validation {
    /// acld's first two natural frequencies of the validation cantilever (Hz).
    pub acld_hz: Vec<f64>,
    /// The paper's model (Hz).
    pub paper_model_hz: [f64; 2],
    /// The experiment (Hz).
    pub experiment_hz: [f64; 2],
    /// acld relative to the paper's model (%).
    pub vs_paper_model_pct: Vec<f64>,
    /// acld relative to the experiment (%).
    pub vs_experiment_pct: Vec<f64>,
    /// Peaks of |w_tip / V| in the FRF (Hz), the first two.
    pub frf_peaks_hz: Vec<f64>,
}

impl Validation {
    /// From acld's natural frequencies and the FRF peaks.
    pub fn new(acld_hz: &[f64], frf_peaks_hz: &[f64]) -> Validation {
        let acld: Vec<f64> = acld_hz.iter().take(2).copied().collect();
        let pct = |refs: [f64; 2]| {
            acld.iter()
                .zip(refs)
                .map(|(a, p)| r(100.0 * (a - p) / p, 1))
                .collect()
        };
        Validation {
            vs_paper_model_pct: pct(PAPER_MODEL_HZ),
            vs_experiment_pct: pct(EXPERIMENT_HZ),
            acld_hz: acld.iter().map(|&f| r(f, 2)).collect(),
            paper_model_hz: PAPER_MODEL_HZ,
            experiment_hz: EXPERIMENT_HZ,
            frf_peaks_hz: frf_peaks_hz.iter().take(2).copied().collect(),
        }
    }
}

/// One row of the claims table.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Claim {
    /// What is compared.
    pub topic: String,
    /// The paper's statement.
    pub paper: String,
    /// What acld computes.
    pub acld: String,
    /// Short comment (computed, e.g. the difference).
    pub comment: String,
}

/// The grid of the sweeps.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct GridSummary {
    /// First frequency (Hz).
    pub from_hz: f64,
    /// Last frequency (Hz).
    pub to_hz: f64,
    /// Step (Hz).
    pub step_hz: f64,
}

/// Everything `summary.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// acld's version.
    pub acld_version: String,
    /// The sweep grid.
    pub grid: GridSummary,
    /// The switched-on criterion, in words.
    pub switch_on_criterion: String,
    /// Per scenario.
    pub scenarios: Vec<ScenarioSummary>,
    /// The validation frequencies.
    pub validation: Option<Validation>,
    /// The claims table.
    pub claims: Vec<Claim>,
}

fn peak(rows: &[&Sample], f: impl Fn(&Sample) -> Option<f64>) -> Option<f64> {
    rows.iter()
        .filter_map(|r| f(r))
        .filter(|x| x.is_finite())
        .fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x))))
        .map(|x| r(x, 2))
}

/// Mode bands from natural frequencies: halfway to the neighbours, clipped to the sweep.
pub fn mode_bands(natural_hz: &[f64], from_hz: f64, to_hz: f64) -> Vec<(usize, f64, (f64, f64))> {
    let mut out = Vec::new();
    for (i, &f) in natural_hz.iter().enumerate() {
        if f > to_hz || f < from_hz {
            continue;
        }
        let lo = if i == 0 {
            from_hz
        } else {
            (0.5 * (natural_hz[i - 1] + f)).max(from_hz)
        };
        let hi = natural_hz
            .get(i + 1)
            .map_or(to_hz, |&n| (0.5 * (f + n)).min(to_hz));
        out.push((i + 1, f, (lo, hi)));
    }
    out
}

type Pick = fn(&Sample) -> Option<&Measures>;

fn switch_band(rows: &[&Sample], pick: Pick) -> Option<SwitchBand> {
    let ratio = |r: &Sample| -> Option<f64> {
        let p = r.passive()?.loss_factor;
        let a = pick(r)?.loss_factor;
        let q = a / p;
        q.is_finite().then_some(q)
    };
    let (imax, best) = rows
        .iter()
        .enumerate()
        .filter_map(|(i, r)| ratio(r).map(|q| (i, q)))
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    if best < SWITCH_ON_RATIO {
        return None;
    }
    let on = |i: usize| ratio(rows[i]).is_some_and(|q| q >= SWITCH_ON_RATIO);
    let mut lo = imax;
    while lo > 0 && on(lo - 1) {
        lo -= 1;
    }
    let mut hi = imax;
    while hi + 1 < rows.len() && on(hi + 1) {
        hi += 1;
    }
    let band = &rows[lo..=hi];
    let v = |r: &Sample| pick(r).and_then(|s| s.voltages.first()).map(|v| v.abs);
    let vs: Vec<f64> = band.iter().filter_map(|r| v(r)).collect();
    let vmin = vs
        .iter()
        .copied()
        .fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.min(x))));
    let vmax = vs
        .iter()
        .copied()
        .fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x))));
    let mean = (!vs.is_empty()).then(|| vs.iter().sum::<f64>() / vs.len() as f64);
    let (from, to) = (rows[lo].freq_hz, rows[hi].freq_hz);
    Some(SwitchBand {
        from_hz: from,
        to_hz: to,
        width_hz: r(to - from, 6),
        voltage_at_start_v: v(rows[lo]).and_then(sig),
        voltage_at_end_v: v(rows[hi]).and_then(sig),
        voltage_min_v: vmin.and_then(sig),
        voltage_max_v: vmax.and_then(sig),
        voltage_mean_v: mean.and_then(sig),
        peak_ratio: sig(best),
    })
}

/// The numbers of one mode band.
pub fn mode_band(rows: &[Sample], mode: usize, natural_hz: f64, band: (f64, f64)) -> ModeBand {
    let inside: Vec<&Sample> = rows
        .iter()
        .filter(|r| r.freq_hz >= band.0 && r.freq_hz <= band.1)
        .collect();
    let levels = |bare: fn(&Sample) -> Option<f64>, of: fn(&Measures) -> Option<f64>| Levels {
        bare: peak(&inside, bare),
        passive: peak(&inside, |r| r.passive().and_then(of)),
        paper: peak(&inside, |r| r.paper().and_then(of)),
        max: peak(&inside, |r| r.max().and_then(of)),
    };
    let ke = levels(
        |r| r.bare.map(|b| b.kinetic_energy_db),
        |s| Some(s.kinetic_energy_db),
    );
    let swl = levels(
        |r| r.bare.and_then(|b| b.sound_power_db),
        |s| s.sound_power_db,
    );
    let nearest: Vec<&Sample> = inside
        .iter()
        .min_by(|a, b| {
            (a.freq_hz - natural_hz)
                .abs()
                .total_cmp(&(b.freq_hz - natural_hz).abs())
        })
        .into_iter()
        .copied()
        .collect();
    let at = |bare: fn(&Sample) -> Option<f64>, of: fn(&Measures) -> Option<f64>| Levels {
        bare: peak(&nearest, bare),
        passive: peak(&nearest, |r| r.passive().and_then(of)),
        paper: peak(&nearest, |r| r.paper().and_then(of)),
        max: peak(&nearest, |r| r.max().and_then(of)),
    };
    let ke_at = at(
        |r| r.bare.map(|b| b.kinetic_energy_db),
        |s| Some(s.kinetic_energy_db),
    );
    let swl_at = at(
        |r| r.bare.and_then(|b| b.sound_power_db),
        |s| s.sound_power_db,
    );
    let lf = |pick: Pick| {
        inside
            .iter()
            .filter_map(|r| pick(r).map(|s| s.loss_factor))
            .filter(|x| x.is_finite())
            .fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x))))
            .and_then(sig)
    };
    let known: Vec<bool> = inside.iter().filter_map(|r| paper_is_max(r)).collect();
    ModeBand {
        mode,
        natural_hz: r(natural_hz, 2),
        band_hz: (r(band.0, 2), r(band.1, 2)),
        ke_reduction_db: Reductions::of(&ke),
        ke_peak_db: ke,
        swl_reduction_db: Reductions::of(&swl),
        swl_peak_db: swl,
        ke_at_natural_db: ke_at,
        swl_at_natural_db: swl_at,
        peak_loss_factor: Levels {
            bare: None,
            passive: lf(Sample::passive),
            paper: lf(Sample::paper),
            max: lf(Sample::max),
        },
        switched_on_max: switch_band(&inside, Sample::max),
        switched_on_paper: switch_band(&inside, Sample::paper),
        paper_root_is_max_share: (!known.is_empty()).then(|| {
            r(
                known.iter().filter(|&&b| b).count() as f64 / known.len() as f64,
                3,
            )
        }),
    }
}

/// Share of the rows where the paper's root is the maximum.
pub fn paper_max_share(rows: &[Sample]) -> Option<f64> {
    let known: Vec<bool> = rows.iter().filter_map(paper_is_max).collect();
    (!known.is_empty()).then(|| {
        r(
            known.iter().filter(|&&b| b).count() as f64 / known.len() as f64,
            3,
        )
    })
}

// ---------------------------------------------------------------------------
// The claims table
// ---------------------------------------------------------------------------

fn num(x: Option<f64>, unit: &str) -> String {
    match x {
        Some(v) if unit.is_empty() => crate::plots::tick(v),
        Some(v) => format!("{} {unit}", crate::plots::tick(v)),
        None => "-".into(),
    }
}

fn scenario<'a>(s: &'a Summary, name: &str) -> Option<&'a ScenarioSummary> {
    s.scenarios.iter().find(|x| x.name == name)
}

fn mode(s: Option<&ScenarioSummary>, m: usize) -> Option<&ModeBand> {
    s?.modes.iter().find(|b| b.mode == m)
}

fn band_text(b: Option<&SwitchBand>) -> String {
    match b {
        None => "no band reaches 2x passive".into(),
        Some(b) => format!(
            "{} to {} V over {} to {} Hz ({} Hz wide)",
            num(b.voltage_at_start_v, "").trim(),
            num(b.voltage_at_end_v, "").trim(),
            b.from_hz,
            b.to_hz,
            b.width_hz
        ),
    }
}

/// The claims table, built from the computed summary only.
pub fn claims(s: &Summary) -> Vec<Claim> {
    let mut out = Vec::new();
    let ss = scenario(s, "paper-ss");
    let cl = scenario(s, "paper-clamped");
    let ca = scenario(s, "paper-cantilever");
    let nat = |sc: Option<&ScenarioSummary>, m: usize| mode(sc, m).map(|b| b.natural_hz);

    for (m, paper, pw) in PAPER
        .ss_voltage_bands
        .map(|b| (b.mode, b.statement, b.width_hz))
    {
        let b = mode(ss, m);
        let paper_band = b.and_then(|b| b.switched_on_paper.as_ref());
        let max_band = b.and_then(|b| b.switched_on_max.as_ref());
        out.push(Claim {
            topic: format!("simply supported, mode {m}: control voltage over the switched-on band"),
            paper: paper.into(),
            acld: format!(
                "paper's rule: {}; true maximum: {} (mode at {})",
                band_text(paper_band),
                band_text(max_band),
                num(nat(ss, m), "Hz")
            ),
            comment: match paper_band {
                Some(pb) => format!("band width {} Hz against the paper's {pw} Hz", pb.width_hz),
                None => "the paper's rule never reaches 2x passive here".into(),
            },
        });
    }
    let w = |m: usize, pick: fn(&ModeBand) -> Option<&SwitchBand>| {
        mode(ss, m).and_then(pick).map(|b| b.width_hz)
    };
    out.push(Claim {
        topic: "simply supported: switched-on bandwidths, modes 1 and 3".into(),
        paper: PAPER.ss_bandwidths.into(),
        acld: format!(
            "paper's rule: {} and {}; true maximum: {} and {}",
            num(w(1, |b| b.switched_on_paper.as_ref()), "Hz"),
            num(w(3, |b| b.switched_on_paper.as_ref()), "Hz"),
            num(w(1, |b| b.switched_on_max.as_ref()), "Hz"),
            num(w(3, |b| b.switched_on_max.as_ref()), "Hz"),
        ),
        comment: match (
            w(1, |b| b.switched_on_paper.as_ref()),
            w(3, |b| b.switched_on_paper.as_ref()),
        ) {
            (Some(a), Some(b)) if b > a => "the band widens with frequency, as in the paper".into(),
            (Some(_), Some(_)) => "the band does not widen with frequency".into(),
            _ => "-".into(),
        },
    });
    for (m, paper) in PAPER.ss_ke_reduction_db {
        let b = mode(ss, m);
        let red = b.map(|b| &b.ke_reduction_db);
        out.push(Claim {
            topic: format!("simply supported, mode {m}: kinetic-energy reduction by the ACLD"),
            paper: format!("{paper} dB"),
            acld: format!(
                "bare to paper's rule {}, bare to passive {}, passive to paper's rule {}, passive to true maximum {} (peak to peak)",
                num(red.and_then(|x| x.bare_to_paper), "dB"),
                num(red.and_then(|x| x.bare_to_passive), "dB"),
                num(red.and_then(|x| x.passive_to_paper), "dB"),
                num(red.and_then(|x| x.passive_to_max), "dB"),
            ),
            comment: match red.and_then(|x| x.bare_to_paper) {
                Some(v) => format!("bare to paper's rule differs by {:+.1} dB", v - paper),
                None => "-".into(),
            },
        });
    }
    {
        let peaks: Vec<String> = [
            ("simply supported", ss),
            ("clamped", cl),
            ("cantilever", ca),
        ]
        .iter()
        .map(|(n, sc)| {
            let l = mode(*sc, 1).map(|b| &b.swl_peak_db);
            format!(
                "{n}: paper's rule {}, true maximum {}",
                num(l.and_then(|l| l.paper), "dB"),
                num(l.and_then(|l| l.max), "dB")
            )
        })
        .collect();
        let below = [ss, cl, ca]
            .iter()
            .filter(|sc| {
                mode(**sc, 1)
                    .and_then(|b| b.swl_peak_db.paper)
                    .is_some_and(|v| v < 0.0)
            })
            .count();
        let below_at = [ss, cl, ca]
            .iter()
            .filter(|sc| {
                mode(**sc, 1)
                    .and_then(|b| b.swl_at_natural_db.paper)
                    .is_some_and(|v| v < 0.0)
            })
            .count();
        out.push(Claim {
            topic: "mode 1: peak radiated sound power with the active ACLD".into(),
            paper: PAPER.mode1_sound_power.into(),
            acld: peaks.join("; "),
            comment: format!("paper's rule below 0 dB over the whole band for {below} of 3 beams, at f_n for {below_at} of 3; the band peaks sit at the edges of the switched-on band, where the rule switches"),
        });
    }
    for (n, sc) in [("simply supported", ss), ("clamped", cl)] {
        let b = mode(sc, 2);
        out.push(Claim {
            topic: format!("{n}, mode 2: left alone by the control"),
            paper: PAPER.mode2_left_alone.into(),
            acld: match b {
                None => "-".into(),
                Some(b) => format!(
                    "mode at {} Hz; peak loss factor passive {}, paper's rule {}, max {}; KE reduction passive to paper's rule {}",
                    b.natural_hz,
                    num(b.peak_loss_factor.passive, ""),
                    num(b.peak_loss_factor.paper, ""),
                    num(b.peak_loss_factor.max, ""),
                    num(b.ke_reduction_db.passive_to_paper, "dB"),
                ),
            },
            comment: match b {
                Some(b) if b.switched_on_paper.is_none() => {
                    "paper's rule never reaches 2x passive in this band: left alone".into()
                }
                Some(b) => format!(
                    "paper's rule switches on over {} Hz",
                    b.switched_on_paper.as_ref().map_or(0.0, |x| x.width_hz)
                ),
                None => "-".into(),
            },
        });
    }
    {
        let widths = |sc: Option<&ScenarioSummary>| -> Vec<String> {
            (1..=3)
                .map(|m| {
                    num(
                        mode(sc, m)
                            .and_then(|b| b.switched_on_paper.as_ref())
                            .map(|x| x.width_hz),
                        "Hz",
                    )
                })
                .collect()
        };
        let narrower = (1..=3)
            .filter(|&m| {
                let c = mode(ca, m)
                    .and_then(|b| b.switched_on_paper.as_ref())
                    .map(|x| x.width_hz);
                let s = mode(ss, m)
                    .and_then(|b| b.switched_on_paper.as_ref())
                    .map(|x| x.width_hz);
                matches!((c, s), (Some(c), Some(s)) if c < s)
            })
            .count();
        out.push(Claim {
            topic: "cantilever: switched-on bands, modes 1-3 (paper's rule)".into(),
            paper: PAPER.cantilever_bands.into(),
            acld: format!(
                "cantilever {}; simply supported {}; clamped {}",
                widths(ca).join(", "),
                widths(ss).join(", "),
                widths(cl).join(", ")
            ),
            comment: format!("cantilever narrower than simply supported in {narrower} of 3 modes"),
        });
    }
    if let Some(v) = &s.validation {
        for i in 0..v.acld_hz.len().min(2) {
            out.push(Claim {
                topic: format!("validation cantilever, mode {}", i + 1),
                paper: format!(
                    "model {} Hz, experiment {} Hz",
                    v.paper_model_hz[i], v.experiment_hz[i]
                ),
                acld: format!("{} Hz", v.acld_hz[i]),
                comment: format!(
                    "{:+.1}% against the paper's model, {:+.1}% against the experiment",
                    v.vs_paper_model_pct[i], v.vs_experiment_pct[i]
                ),
            });
        }
    }
    if let Some(sc) = ss {
        if let Some(f1) = sc.natural_frequencies_hz.first() {
            out.push(Claim {
                topic: "simply supported, treated first mode".into(),
                paper: PAPER.ss_first_mode.into(),
                acld: format!(
                    "{} Hz (bare beam {})",
                    r(*f1, 2),
                    num(
                        sc.bare_natural_frequencies_hz.first().map(|f| r(*f, 2)),
                        "Hz"
                    )
                ),
                comment: "see 'Where acld differs'".into(),
            });
        }
    }
    out
}
