//! The report's section "Tuned and fitted controllers": on the three paper beams,
//! the PD controller `acld tune` designs and the rational controllers `acld
//! fit-controller` fits to the ideal strategies, against the passive beam and the
//! ideal (open-loop) strategies themselves, in one table and one figure per beam;
//! where a fitted controller's loop is unstable, which poles cross, and whether a
//! collocated sensor, a lower order or a roll-off makes it stable.
//!
//! Cost: one tune of 6 starts per beam, the three beams in parallel; every fit and
//! stability verdict is a small linear problem or eigenproblem.

use super::{Context, Out};
use crate::ideal_control::{self, fit_controller, ideal_points, FittedController, Ideal, RollOff};
use crate::plots::{self, colors, Dash, Line, YScale};
use acld_control::fit::FitMethod;
use acld_control::tuning::{
    self, Assessment, BandResponse, Constraints, Cutoff, RefinedVerdict, TuneObjective, TuneOptions,
};
use acld_control::{ClosedLoop, Feedback, HostDamping, PoleKind, Sensor, Stability};
use acld_core::{acoustics, scenarios, Layout};
use num_complex::Complex64 as c64;
use rayon::prelude::*;
use std::f64::consts::PI;
use std::fmt::Write as _;

/// The band of every design and comparison (Hz).
pub const BAND_HZ: (f64, f64) = (10.0, 1000.0);
/// Band frequencies (evenly spaced).
pub const POINTS: usize = 400;
/// The fitted controllers' order (poles, conjugates counted).
pub const ORDER: usize = 8;
/// The tuned design's voltage limit (V), as in the README's tuning table.
pub const MAX_VOLTAGE: f64 = 50.0;
/// The roll-off tried: second order at twice the band's top.
pub const ROLL_OFF: RollOff = RollOff {
    corner_hz: 2000.0,
    order: 2,
};

/// The paper's beams: scenario, label, point sensor position.
const BEAMS: [(&str, &str, f64); 3] = [
    ("paper-ss", "simply supported", 0.5),
    ("paper-clamped", "clamped-clamped", 0.5),
    ("paper-cantilever", "cantilever", 1.0),
];

/// The variants of the stability study: sensor (point or the patch's extension),
/// order, roll-off.
const VARIANTS: [(bool, usize, bool); 7] = [
    (false, ORDER, false),
    (false, 4, false),
    (false, 2, false),
    (false, ORDER, true),
    (true, ORDER, false),
    (true, 4, false),
    (true, ORDER, true),
];

/// A pole that crosses, in words.
struct Crossing {
    /// The factor on `H` at which the loop first loses stability.
    factor: f64,
    /// Its kind, frequency (Hz) and whether it is above the band.
    what: String,
}

/// One fitted controller and its closed loop.
struct Fitted {
    rms: f64,
    max_re: f64,
    unstable: usize,
    /// The unstable poles at the full controller: `(kind, Re, Im)`, largest Re first.
    rhp: Vec<(PoleKind, f64, f64)>,
    /// The band's loop gain range `min |L|`, `max |L|`.
    loop_gain: (f64, f64),
    crossing: Option<Crossing>,
    ke_db: f64,
    power_db: Option<f64>,
    peak_v: f64,
    ke_curve: Vec<f64>,
}

/// One variant's verdict per ideal strategy.
type Cell = Result<(f64, f64, f64, bool), String>;

struct Beam {
    label: &'static str,
    name: &'static str,
    xs: f64,
    freqs: Vec<f64>,
    passive: Assessment,
    passive_power_db: Option<f64>,
    passive_curve: Vec<f64>,
    tuned: Assessment,
    /// The tuned design's low-pass (searched, Hz) and its verdicts on every pole of
    /// the refined models.
    tuned_cutoff_hz: Option<f64>,
    tuned_refined: Vec<RefinedVerdict>,
    tuned_holds: bool,
    tuned_proportional_only: bool,
    tuned_power_db: Option<f64>,
    tuned_curve: Vec<f64>,
    resolves_to_hz: f64,
    /// Per ideal: band-averaged KE, power (dB), peak |V|, and the KE curve.
    ideals: Vec<(f64, Option<f64>, f64, Vec<f64>)>,
    /// Per ideal, the point-sensor fit at [`ORDER`].
    fitted: Vec<Result<Fitted, String>>,
    /// Per ideal, the collocated (extension) fit at [`ORDER`].
    fitted_ext: Vec<Result<Fitted, String>>,
    /// The sign of KD that makes small collocated rate feedback stable (0: neither
    /// or both), and per ideal the share of the band where the collocated `Im H*` has
    /// that sign (a dissipative rate law's).
    dissipative: (f64, Vec<f64>),
    /// Per variant of [`VARIANTS`], per ideal: rms error, largest Re, band KE (dB), stable.
    study: Vec<Vec<Cell>>,
}

/// A pole in words: an oscillatory one by its kind and frequency, a real one
/// (exponential growth, no frequency) by its kind and rate.
fn pole_name(kind: PoleKind, re: f64, im: f64) -> String {
    if im.abs() <= 1e-9 * re.abs().max(1.0) {
        let what = match kind {
            PoleKind::Other | PoleKind::Flexural => "flexural",
            k => kind_name(k),
        };
        format!("a real {what} pole at s = {re:+.3e} 1/s")
    } else {
        // Three significant digits: the same pole on nearby loops reads the same.
        let hz = im / (2.0 * PI);
        let step = 10f64.powf(hz.abs().log10().floor() - 2.0).max(1.0);
        format!(
            "a {} pole at {:.0} Hz",
            kind_name(kind),
            (hz / step).round() * step
        )
    }
}

fn kind_name(k: PoleKind) -> &'static str {
    match k {
        PoleKind::Flexural => "flexural",
        PoleKind::Axial => "constraining-layer axial",
        PoleKind::Dissipation => "GHM relaxation",
        PoleKind::Filter => "controller",
        PoleKind::Other => "other",
    }
}

fn db_mean(values_db: impl Iterator<Item = f64>, db: fn(f64) -> f64) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for x in values_db {
        sum += 1e-12 * 10f64.powf(x / 10.0);
        n += 1;
    }
    db(sum / n.max(1) as f64)
}

/// The KE curve (dB re 1e-12 J) of `cl`'s law over `freqs`.
fn ke_curve(cl: &ClosedLoop, freqs: &[f64]) -> Result<Vec<f64>, String> {
    freqs
        .par_iter()
        .map_init(
            || cl.model.workspace(),
            |ws, &f| {
                let w = 2.0 * PI * f;
                let (q, _) = cl.frequency_response(w, ws).map_err(|e| e.to_string())?;
                Ok(acoustics::energy_db(cl.model.kinetic_energy(w, &q)))
            },
        )
        .collect()
}

fn stable_at(cl: &ClosedLoop, g: f64) -> Result<bool, String> {
    cl.is_stable(g).map_err(|e| e.to_string())
}

/// The first factor in (0, 1] on the controller at which the loop loses stability
/// (a scan of 4 a decade from 1e-4, then 7 bisections: to 1%), and the pole with the
/// largest real part just beyond it.
fn first_crossing(cl: &ClosedLoop) -> Result<Option<Crossing>, String> {
    let mut lo = 0.0;
    let scan = (0..=16).map(|i| 10f64.powf(-4.0 + 0.25 * i as f64));
    for g in scan {
        if stable_at(cl, g)? {
            lo = g;
            continue;
        }
        let mut hi = g;
        for _ in 0..7 {
            let mid = 0.5 * (lo + hi);
            if stable_at(cl, mid)? {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let poles = cl.poles(hi).map_err(|e| e.to_string())?;
        let p = poles
            .iter()
            .filter(|p| p.im >= 0.0)
            .max_by(|a, b| a.re.total_cmp(&b.re));
        return Ok(p.map(|p| Crossing {
            factor: hi,
            what: pole_name(p.kind, p.re, p.im),
        }));
    }
    Ok(None)
}

/// The closed loop of fitted controllers on `cl` (its sensor): the verdict, the
/// band's measures.
fn assess(
    cl: &mut ClosedLoop,
    sensor: Sensor,
    ctl: &[FittedController],
    band: &BandResponse,
    detail: bool,
) -> Result<Fitted, String> {
    cl.feedback = ideal_control::feedback(sensor, ctl);
    let poles = cl.poles(1.0).map_err(|e| e.to_string())?;
    let verdict = Stability::of(poles.iter().map(|p| c64::new(p.re, p.im)));
    let max_re = verdict.max_real_part;
    let mut rhp: Vec<(PoleKind, f64, f64)> = poles
        .iter()
        .filter(|p| verdict.is_unstable(p.re) && p.im >= 0.0)
        .map(|p| (p.kind, p.re, p.im))
        .collect();
    rhp.sort_by(|a, b| b.1.total_cmp(&a.1));
    let unstable = verdict.unstable;
    let h = |k: usize, s: c64| ctl[k].at(s);
    let out = band.evaluate(&h).map_err(|e| e.to_string())?;
    let (mut lmin, mut lmax) = (f64::INFINITY, 0.0f64);
    let (crossing, ke_curve) = if detail {
        let mut ws = cl.ghm_model.workspace();
        let single = cl.feedback.single_sensor();
        for &f in band.freqs_hz.iter().filter(|_| single) {
            let l = cl
                .loop_at(2.0 * PI * f, &mut ws)
                .map_err(|e| e.to_string())?
                .norm();
            lmin = lmin.min(l);
            lmax = lmax.max(l);
        }
        (first_crossing(cl)?, ke_curve(cl, &band.freqs_hz)?)
    } else {
        (None, Vec::new())
    };
    Ok(Fitted {
        rms: ctl
            .iter()
            .map(|c| c.fit.rms_relative_error)
            .fold(0.0, f64::max),
        max_re,
        unstable,
        rhp,
        loop_gain: (lmin, lmax),
        crossing,
        ke_db: out.kinetic_energy_db(),
        power_db: out.sound_power_db(),
        peak_v: out.peak_voltage.iter().cloned().fold(0.0, f64::max),
        ke_curve,
    })
}

fn beam((name, label, xs): (&'static str, &'static str, f64)) -> Result<Beam, String> {
    let err = |e: acld_control::ControlError| e.to_string();
    // As `acld tune` and `acld fit-controller` by default: the GHM state space on the
    // assumed modes 12/12 (the section's text says so), not the default elements.
    let layout = Layout::new(scenarios::builtin(name).map_err(|e| e.to_string())?)
        .and_then(|l| crate::accuracy::on_assumed_modes(&l))
        .map_err(|e| e.to_string())?;
    let np = layout.patches().len();
    let point = Sensor::Point { xi: xs };
    // The low-pass searched as `acld tune` does by default, so that the design holds
    // on every pole of the refined models (elements at 20 and 40).
    let rolled = tuning::tune_rolled_off(
        &layout,
        point,
        Cutoff::Search,
        TuneObjective::KineticEnergy,
        Constraints {
            max_voltage: Some(vec![MAX_VOLTAGE; np]),
            ..Constraints::default()
        },
        BAND_HZ,
        POINTS,
        &TuneOptions {
            starts: 6,
            iterations: 100,
            ..TuneOptions::default()
        },
    )
    .map_err(err)?;
    let tuner = &rolled.tuner;
    let result = rolled.result.clone();
    let freqs = tuner.band.freqs_hz.clone();
    let mut cl = tuner.closed_loop().map_err(err)?;
    let band = BandResponse::new(&cl.model, cl.sensor_rows(), &freqs, true).map_err(err)?;
    let passive_curve = ke_curve(&cl, &freqs)?;
    let passive_power_db = band
        .evaluate(&|_, _| c64::new(0.0, 0.0))
        .map_err(err)?
        .sound_power_db();
    cl.feedback = tuner.feedback(&result.best.gains);
    let tuned_curve = ke_curve(&cl, &freqs)?;
    let tuned_fb = cl.feedback.clone();
    let tuned_power_db = band
        .evaluate(&|k, s| tuned_fb.controller(k, s))
        .map_err(err)?
        .sound_power_db();

    let methods = [FitMethod::VectorFitting, FitMethod::FixedPoles];
    let point_ideal = ideal_points(&layout, point, &Ideal::ALL, &freqs)?;
    let ideals = point_ideal
        .iter()
        .map(|pts| {
            (
                db_mean(
                    pts.iter().map(|p| p.kinetic_energy_db),
                    acoustics::energy_db,
                ),
                pts.iter()
                    .map(|p| p.sound_power_db)
                    .collect::<Option<Vec<f64>>>()
                    .map(|v| db_mean(v.into_iter(), acoustics::power_db)),
                pts.iter()
                    .flat_map(|p| p.voltages.iter().map(|v| v.norm()))
                    .fold(0.0, f64::max),
                pts.iter().map(|p| p.kinetic_energy_db).collect(),
            )
        })
        .collect();
    let fit_all = |pts: &[ideal_control::IdealPoint], order: usize, roll: bool| {
        (0..np)
            .map(|k| fit_controller(pts, k, order, &methods, roll.then_some(ROLL_OFF)))
            .collect::<Result<Vec<_>, String>>()
    };
    let fitted = point_ideal
        .iter()
        .map(|pts| assess(&mut cl, point, &fit_all(pts, ORDER, false)?, &band, true))
        .collect();

    // The study: each variant's sensor, order and roll-off.
    let extension = Sensor::Extension { patch: 0 };
    let ext_ideal = ideal_points(&layout, extension, &Ideal::ALL, &freqs)?;
    let mut own = Feedback::common(np, extension, 0.0, 0.0);
    for (k, l) in own.loops.iter_mut().enumerate() {
        l.sensor = Sensor::Extension { patch: k };
    }
    let mut ext_cl = ClosedLoop::new(&layout, own, HostDamping::Reject).map_err(err)?;
    let ext_band =
        BandResponse::new(&ext_cl.model, ext_cl.sensor_rows(), &freqs, false).map_err(err)?;
    // Which sign of small collocated rate feedback (H = KD s) is stable.
    let mut rate_stable = |kd: f64| -> Result<bool, String> {
        for l in ext_cl.feedback.loops.iter_mut() {
            (l.kp, l.kd, l.rational) = (0.0, kd, None);
        }
        stable_at(&ext_cl, 1.0)
    };
    let sign = match (rate_stable(-1e-3)?, rate_stable(1e-3)?) {
        (true, false) => -1.0,
        (false, true) => 1.0,
        _ => 0.0,
    };
    let dissipative = (
        sign,
        ext_ideal
            .iter()
            .map(|pts| {
                pts.iter().filter(|p| sign * p.transfer(0).im > 0.0).count() as f64
                    / pts.len().max(1) as f64
            })
            .collect(),
    );
    let fitted_ext = ext_ideal
        .iter()
        .map(|pts| {
            assess(
                &mut ext_cl,
                extension,
                &fit_all(pts, ORDER, false)?,
                &ext_band,
                true,
            )
        })
        .collect();
    let study = VARIANTS
        .iter()
        .map(|&(ext, order, roll)| {
            let (ideal, sensor) = if ext {
                (&ext_ideal, extension)
            } else {
                (&point_ideal, point)
            };
            ideal
                .iter()
                .map(|pts| -> Cell {
                    let ctl = fit_all(pts, order, roll)?;
                    let (c, b) = if ext {
                        (&mut ext_cl, &ext_band)
                    } else {
                        (&mut cl, &band)
                    };
                    let a = assess(c, sensor, &ctl, b, false)?;
                    Ok((a.rms, a.max_re, a.ke_db, a.unstable == 0))
                })
                .collect()
        })
        .collect();
    Ok(Beam {
        label,
        name,
        xs,
        freqs,
        passive: result.passive,
        passive_power_db,
        passive_curve,
        tuned: result.best,
        tuned_cutoff_hz: rolled.cutoff_hz,
        tuned_refined: rolled.refined.clone(),
        tuned_holds: rolled.holds,
        tuned_proportional_only: rolled.proportional_only,
        tuned_power_db,
        tuned_curve,
        resolves_to_hz: result.resolves_to_hz,
        ideals,
        fitted,
        fitted_ext,
        dissipative,
        study,
    })
}

fn opt(x: Option<f64>, digits: usize) -> String {
    x.map_or("-".into(), |v| format!("{v:.digits$}"))
}

fn figure(b: &Beam) -> plots::Figure {
    let mut f = plots::Figure::new(
        &format!(
            "{} beam: controllers against the ideal strategies (1 Pa, sensor w(xi = {}))",
            b.label, b.xs
        ),
        plots::FREQ,
        "Kinetic energy (dB re 1e-12 J)",
        YScale::Linear,
    );
    f.x_range = Some(BAND_HZ);
    let line = |label: String, ys: &[f64], color, dash, width| Line {
        label,
        points: b
            .freqs
            .iter()
            .zip(ys)
            .map(|(&x, &y)| (x, Some(y)))
            .collect(),
        color,
        dash,
        width,
    };
    f.lines.push(line(
        "passive (V = 0)".into(),
        &b.passive_curve,
        colors::PASSIVE,
        Dash::Solid,
        2,
    ));
    // Each fitted controller in its ideal's colour, solid and thin.
    let styles = [
        (colors::MAX, Dash::Dashed),
        (colors::BARE, Dash::Dotted),
        (colors::OTHER, Dash::LongDash),
    ];
    for (i, ideal) in Ideal::ALL.iter().enumerate() {
        f.lines.push(line(
            format!("ideal {} (open loop)", ideal.describe()),
            &b.ideals[i].3,
            styles[i].0,
            styles[i].1,
            if i == 1 { 3 } else { 2 },
        ));
    }
    f.lines.push(line(
        format!(
            "tuned PD (KP {:.3e}, KD {:.3e})",
            b.tuned.gains.kp[0], b.tuned.gains.kd[0]
        ),
        &b.tuned_curve,
        colors::PAPER,
        Dash::Solid,
        2,
    ));
    if let Some(Ok(fit)) = b.fitted.get(1) {
        f.lines.push(line(
            format!(
                "fitted to min KE, order {ORDER}{}",
                if fit.unstable > 0 {
                    " (UNSTABLE loop: not reachable)"
                } else {
                    ""
                }
            ),
            &fit.ke_curve,
            colors::BARE,
            Dash::Solid,
            1,
        ));
    }
    f.legend = plots::LegendPosition::UpperRight;
    f
}

/// `tune` certifies the band the model resolves, and checks every pole of the
/// refined models (elements at 2 and 4 times the count) with its searched low-pass:
/// the verdict says both.
fn tuned_verdict(b: &Beam) -> String {
    let t = &b.tuned;
    let band = match &t.band_stability {
        Some(s) if s.stable => format!("stable to {:.0} Hz", s.resolves_to_hz),
        _ => "**unstable**".to_string(),
    };
    let counts: Vec<String> = b
        .tuned_refined
        .iter()
        .map(|r| r.elements.to_string())
        .collect();
    let refined = if b.tuned_holds {
        format!(
            "stable on every pole of {} elements (also at the gain margin's ends)",
            counts.join(" and ")
        )
    } else {
        let fail = b.tuned_refined.iter().find(|r| !r.holds());
        format!(
            "**not stable on every pole of the refined models**{}",
            fail.map_or(String::new(), |r| format!(
                " ({} elements: {} poles, the lowest at {} Hz)",
                r.elements,
                r.unstable_poles,
                opt(r.lowest_unstable_hz, 0)
            ))
        )
    };
    format!("{band} on the tuning model; {refined}")
}

fn table(md: &mut String, b: &Beam) {
    let _ = writeln!(
        md,
        "### {} beam (point sensor w(xi = {}))\n\n| design | law | closed loop | band KE (dB re 1e-12 J) | band sound power (dB re 1e-12 W) | peak abs(V) (V) | fit rms error |\n|---|---|---|---|---|---|---|",
        b.label, b.xs
    );
    let _ = writeln!(
        md,
        "| passive | V = 0 | stable | {:.2} | {} | 0 | |",
        b.passive.band.kinetic_energy_db(),
        opt(b.passive_power_db, 2)
    );
    for (i, ideal) in Ideal::ALL.iter().enumerate() {
        let (ke, pw, v, _) = &b.ideals[i];
        let _ = writeln!(
            md,
            "| ideal {} | open loop, V*(w) for the known load | (no loop) | {ke:.2} | {} | {v:.2} | |",
            ideal.describe(),
            opt(*pw, 2)
        );
    }
    let t = &b.tuned;
    let _ = writeln!(
        md,
        "| tuned PD (`acld tune`, objective ke) | KP = {:.4e} V/m, KD = {:.4e} V s/m{} | {}, GM {} dB, PM {} | {:.2} | {} | {:.2} | |",
        t.gains.kp[0],
        t.gains.kd[0],
        match b.tuned_cutoff_hz {
            Some(c) => format!(", low-pass at {c:.0} Hz (searched)"),
            None if b.tuned_proportional_only =>
                " (proportional only: no low-pass tried held with KD)".to_string(),
            None => String::new(),
        },
        tuned_verdict(b),
        opt(t.gain_margin_db, 2),
        acld_control::phase_margin_text(t.phase_margin_deg),
        t.band.kinetic_energy_db(),
        opt(b.tuned_power_db, 2),
        t.band.peak_voltage.iter().cloned().fold(0.0, f64::max)
    );
    for (i, ideal) in Ideal::ALL.iter().enumerate() {
        match &b.fitted[i] {
            Ok(f) => {
                let verdict = if f.unstable == 0 {
                    format!("stable (largest Re {:.3e} rad/s)", f.max_re)
                } else {
                    format!(
                        "**unstable**: {} poles in the right half-plane, largest Re {:.3e} rad/s",
                        f.unstable, f.max_re
                    )
                };
                let _ = writeln!(
                    md,
                    "| fitted to {} (`acld fit-controller`) | order {ORDER} rational H(s) | {verdict} | {:.2}{} | {} | {:.2} | {:.2e} |",
                    ideal.describe(),
                    f.ke_db,
                    if f.unstable > 0 { " (not reachable)" } else { "" },
                    opt(f.power_db, 2),
                    f.peak_v,
                    f.rms
                );
            }
            Err(e) => {
                let _ = writeln!(
                    md,
                    "| fitted to {} | order {ORDER} | fit failed: {e} | | | | |",
                    ideal.describe()
                );
            }
        }
    }
    md.push('\n');
    bullets(md, b, &b.fitted, "");
    md.push('\n');
    let _ = writeln!(
        md,
        "With the patch's own axial extension as the sensor (collocated), order {ORDER}:\n"
    );
    bullets(md, b, &b.fitted_ext, "collocated, ");
    md.push('\n');
}

/// Where each fitted loop is unstable and what crosses.
fn bullets(md: &mut String, b: &Beam, fitted: &[Result<Fitted, String>], what: &str) {
    for (i, ideal) in Ideal::ALL.iter().enumerate() {
        let f = match &fitted[i] {
            Ok(f) => f,
            Err(e) => {
                let _ = writeln!(md, "- {what}fitted to {}: no fit ({e}).", ideal.describe());
                continue;
            }
        };
        let mut s = format!(
            "- {what}fitted to {} (rms error {:.2e}): loop gain abs(L) from {:.2} to {:.3e} in the band",
            ideal.describe(),
            f.rms,
            f.loop_gain.0,
            f.loop_gain.1
        );
        if f.unstable == 0 {
            s.push_str("; stable.");
        } else {
            let list: Vec<String> = f
                .rhp
                .iter()
                .take(4)
                .map(|&(k, re, im)| {
                    let hz = im / (2.0 * PI);
                    let name = pole_name(k, re, im);
                    if im.abs() <= 1e-9 * re.abs().max(1.0) {
                        name
                    } else {
                        format!(
                            "{name} (Re {re:+.3e}){}",
                            if hz > b.resolves_to_hz {
                                ", above what the model resolves"
                            } else if hz > BAND_HZ.1 {
                                ", above the band"
                            } else {
                                ", in the band"
                            }
                        )
                    }
                })
                .collect();
            let _ = write!(
                s,
                "; unstable poles at the full controller: {}",
                list.join("; ")
            );
            if f.rhp.len() > 4 {
                let _ = write!(s, " and {} more", f.rhp.len() - 4);
            }
            match &f.crossing {
                Some(c) => {
                    let _ = write!(
                        s,
                        ". Scaled down, the loop is stable up to {:.3} times the fit ({:+.1} dB); the first to cross is {}.",
                        c.factor,
                        20.0 * c.factor.log10(),
                        c.what
                    );
                }
                None => s.push('.'),
            }
        }
        let _ = writeln!(md, "{s}");
    }
}

fn study_table(md: &mut String, beams: &[Beam]) {
    md.push_str(
        "| beam | sensor | order | roll-off | max loss factor: rms error, largest Re (rad/s) | min KE | min sound power |\n|---|---|---|---|---|---|---|\n",
    );
    for b in beams {
        for (v, &(ext, order, roll)) in VARIANTS.iter().enumerate() {
            let cells: Vec<String> = b.study[v]
                .iter()
                .map(|c| match c {
                    Ok((rms, re, ke, true)) => {
                        format!("{rms:.2e}, {re:.2e}: **stable**, band KE {ke:.2} dB")
                    }
                    Ok((rms, re, _, _)) => format!("{rms:.2e}, {re:+.2e}: unstable"),
                    Err(e) => format!("no fit ({})", e.chars().take(60).collect::<String>()),
                })
                .collect();
            let _ = writeln!(
                md,
                "| {} | {} | {order} | {} | {} |",
                b.label,
                if ext {
                    "extension (collocated)".to_string()
                } else {
                    format!("w(xi = {})", b.xs)
                },
                if roll {
                    format!("{}nd order at {} Hz", ROLL_OFF.order, ROLL_OFF.corner_hz)
                } else {
                    "none".into()
                },
                cells.join(" | ")
            );
        }
    }
}

/// The section's markdown: with `reproduce` (the paper beams) and
/// `Sections::tuning` on (the default).
pub fn section(ctx: &Context, out: &mut Out) -> Result<String, String> {
    if !ctx.reproduce || !ctx.opts.sections.tuning {
        return Ok(String::new());
    }
    let beams: Vec<Beam> = BEAMS
        .par_iter()
        .map(|&b| beam(b))
        .collect::<Result<_, String>>()?;
    let mut md = String::from("\n## Tuned and fitted controllers\n\n");
    let _ = writeln!(
        md,
        "Over {}-{} Hz ({POINTS} points, 1 Pa): the PD controller `acld tune` designs (band-averaged kinetic energy minimized; gain margin 6 dB, phase margin 30 deg, abs(V) <= {MAX_VOLTAGE} V; 6 starts), and the order-{ORDER} rational controllers `acld fit-controller` fits (best of vector fitting and the fixed-pole fit) to H*(w) = -V*(w)/y(w) of each ideal strategy, against the passive beam and the ideal strategies themselves, which are open loop: they need the load known in advance. Band averages are of the energy, then in dB. Stability is by the closed-loop poles of plant (GHM realization on the scenario's assumed modes, as `acld tune` and `acld fit-controller` are run here; the tuned PD is also checked on every pole of {} and {} elements of order {}) and controller states together; a pole whose real part is zero to rounding (1e-13 of the largest abs(lambda): an undamped mode) does not decide it. A phase margin is the least phase error, lag or lead, that puts a unit-gain crossing on -1: the 30 deg bound is on that magnitude.\n",
        BAND_HZ.0,
        BAND_HZ.1,
        tuning::REFINEMENTS[0] * acld_core::layout::DEFAULT_ELEMENTS,
        tuning::REFINEMENTS[1] * acld_core::layout::DEFAULT_ELEMENTS,
        acld_core::layout::DEFAULT_ORDER
    );
    for b in &beams {
        table(&mut md, b);
        let rel = format!("{}/tuning-ke.svg", b.name);
        out.figure(&rel, &figure(b))?;
        let _ = writeln!(
            md,
            "![{} beam: controllers against the ideal strategies]({rel})\n",
            b.label
        );
    }
    md.push_str("### Can a fitted controller be made stable?\n\n");
    let _ = writeln!(
        md,
        "Each ideal strategy refitted with the patch's own axial extension as the sensor (collocated with the actuation), at lower orders, and behind a roll-off (the fit of H*(w) (1 + jw/w_c)^2 times (w_c/(s + w_c))^2: the same fit in the band, 40 dB a decade less above {} Hz). Each cell: the fit's rms relative error, the closed loop's largest real part, and for a stable loop the band-averaged kinetic energy.\n",
        ROLL_OFF.corner_hz
    );
    study_table(&mut md, &beams);
    let (stable, total) =
        beams
            .iter()
            .flat_map(|b| b.study.iter().flatten())
            .fold((0, 0), |(s, t), c| match c {
                Ok((_, _, _, stable)) => (s + usize::from(*stable), t + 1),
                Err(_) => (s, t + 1),
            });
    let _ = writeln!(
        md,
        "\n{stable} of {total} fitted controllers close a stable loop.\n"
    );
    md.push_str(&findings(&beams));
    Ok(md)
}

/// The section's conclusions, from the numbers above.
fn findings(beams: &[Beam]) -> String {
    let mut md = String::from("**What this shows.**\n\n");
    let range = |v: &mut dyn Iterator<Item = f64>| {
        v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        })
    };
    let point: Vec<&Fitted> = beams
        .iter()
        .flat_map(|b| b.fitted.iter().flatten())
        .collect();
    let ext: Vec<&Fitted> = beams
        .iter()
        .flat_map(|b| b.fitted_ext.iter().flatten())
        .collect();
    let stable = |v: &[&Fitted]| v.iter().filter(|f| f.unstable == 0).count();
    let margin_db = |v: &[&Fitted]| {
        range(
            &mut v
                .iter()
                .filter_map(|f| f.crossing.as_ref())
                .map(|c| 20.0 * c.factor.log10()),
        )
    };
    let (pl, ph) = range(&mut point.iter().map(|f| f.loop_gain.1));
    let (pm_lo, pm_hi) = margin_db(&point);
    let _ = writeln!(
        md,
        "- Point sensor, order {ORDER}: {} of {} fitted loops are stable. The ideal strategies are high-gain loops: the largest abs(L) in the band is {pl:.0} to {ph:.0}. A fit fixes H only in the band; scaled down, the loops are stable only below {:.0} to {:.0} dB of the fit. The actuator (the patch's end moments) and the sensor (w at a point) are not collocated, so the sign of each mode's actuator-sensor product alternates from mode to mode and the plant's phase is not bounded: on the simply supported and clamped beams the poles that cross first are flexural modes just above the band (spillover), and real poles crossing through s = 0 are the static loop gain below the band, where the fit is free too. On the cantilever the tip sensor's H* is not well fitted at all (rms error 0.4 to 1), and modes in the band cross.",
        stable(&point),
        point.len(),
        pm_hi,
        pm_lo
    );
    let (el, _) = range(&mut ext.iter().map(|f| f.loop_gain.0));
    let (_, ehh) = range(&mut ext.iter().map(|f| f.loop_gain.1));
    let (erl, erh) = range(&mut ext.iter().map(|f| f.rms));
    let (il, ih) = range(&mut beams.iter().flat_map(|b| b.dissipative.1.iter().cloned()));
    let signs: Vec<f64> = beams.iter().map(|b| b.dissipative.0).collect();
    let mut firsts: Vec<String> = ext
        .iter()
        .filter_map(|f| f.crossing.as_ref().map(|c| c.what.clone()))
        .collect();
    firsts.sort();
    firsts.dedup();
    let (rl, rh) = range(&mut beams.iter().map(|b| b.resolves_to_hz));
    let sign_text = if signs.iter().all(|&x| x == signs[0] && x != 0.0) {
        format!(
            "KD {} 0 here: a small KD of that sign keeps the loop stable on every beam, of the other sign not",
            if signs[0] < 0.0 { "<" } else { ">" }
        )
    } else {
        format!("the stable sign of a small KD per beam: {signs:?}")
    };
    let _ = writeln!(
        md,
        "- Collocated extension sensor, order {ORDER}: {} of {} are stable, although the fits are close (rms error {erl:.1e} to {erh:.1e}) and the loop gain in the band is moderate (abs(L) from {el:.2} to {ehh:.2}). Collocation makes rate feedback of one sign dissipative ({sign_text}). H* has the imaginary part of that dissipative sign over only {:.0}% to {:.0}% of the band: over the rest it acts as rate feedback of the destabilizing sign, feeding energy into the modes, and flexural modes in the band are among the unstable poles. The ideal voltage is optimal for one known load at each frequency. Nothing in that optimum makes it a stabilizing feedback. Scaled down, the first to cross are {} (the model resolves up to {:.0} to {:.0} Hz): a boundary above that is the truncation's.",
        stable(&ext),
        ext.len(),
        100.0 * il,
        100.0 * ih,
        firsts.join("; "),
        rl,
        rh
    );
    let stable_cells: Vec<String> = beams
        .iter()
        .flat_map(|b| {
            VARIANTS
                .iter()
                .zip(&b.study)
                .flat_map(move |(&(e, order, roll), row)| {
                    row.iter().zip(Ideal::ALL).filter_map(move |(c, ideal)| match c {
                        Ok((rms, _, ke, true)) => Some(format!(
                            "{} beam, {} sensor, order {order}{}, fitted to {} (rms error {rms:.2}): band KE {ke:.2} dB against {:.2} dB passive",
                            b.label,
                            if e { "extension" } else { "point" },
                            if roll { " with the roll-off" } else { "" },
                            ideal.describe(),
                            b.passive.band.kinetic_energy_db()
                        )),
                        _ => None,
                    })
                })
        })
        .collect();
    let _ = writeln!(
        md,
        "- Lower order and roll-off: the roll-off leaves the fit in the band as it was (its rms error changes only by what the refit of H* (1 + jw/w_c)^2 costs) and cuts the loop gain above {} Hz, but no loop at order 4 or more becomes stable. The stable ones: {}. A controller that low-order does not follow the ideal, and it gains little or nothing over the passive beam.",
        ROLL_OFF.corner_hz,
        if stable_cells.is_empty() {
            "none".to_string()
        } else {
            stable_cells.join("; ")
        }
    );
    let gains: Vec<String> = beams
        .iter()
        .map(|b| {
            format!(
                "{:+.2} dB on the {} beam",
                b.tuned.band.kinetic_energy_db() - b.passive.band.kinetic_energy_db(),
                b.label
            )
        })
        .collect();
    let rolled: Vec<String> = beams
        .iter()
        .filter_map(|b| {
            b.tuned_cutoff_hz
                .map(|c| format!("{c:.0} Hz on the {} beam", b.label))
        })
        .collect();
    let failed: Vec<&str> = beams
        .iter()
        .filter(|b| !b.tuned_holds)
        .map(|b| b.label)
        .collect();
    let mut caveat = String::new();
    if !rolled.is_empty() {
        let _ = write!(
            caveat,
            " Without a low-pass the tuned point-sensor loop is certified only up to what the tuning model resolves, and modes above it (the model's highest, which on a refined model include the beam's own) are destabilized; tune's search puts the first-order low-pass at {} (the highest of 8, 4, 2, 1, 1/2, 1/4 and 1/8 times the band's top for which the design, retuned behind it, is stable on every pole of 20 and 40 elements).",
            rolled.join(", ")
        );
    }
    let proportional: Vec<&str> = beams
        .iter()
        .filter(|b| b.tuned_proportional_only)
        .map(|b| b.label)
        .collect();
    if !proportional.is_empty() {
        let _ = write!(
            caveat,
            " On the {} no low-pass tried held (a large KP behind a low-pass lags at the refined mesh's barely damped high modes and feeds half of them), so the design is proportional feedback alone (KD = 0, no low-pass), which moves an undamped mode along the imaginary axis, to first order, rather than across it.",
            beams_named(&proportional)
        );
    }
    if !failed.is_empty() {
        let _ = write!(
            caveat,
            " On the {} beam no cutoff tried made the design stable on every pole of the refined models: it is certified only up to what the tuning model resolves.",
            failed.join(" and ")
        );
    }
    let _ = writeln!(
        md,
        "- The tuned PD controller is designed for the margins first and is the buildable design here: band-averaged KE {} against passive, far from the ideal strategies' reductions, which need the load known in advance.{caveat}\n",
        gains.join(", ")
    );
    md
}

/// "the cantilever beam", "the simply supported and clamped-clamped beams", "the a, b and
/// c beams": the report's prose names of beams.
fn beams_named(labels: &[&str]) -> String {
    let list = match labels {
        [] => String::new(),
        [one] => (*one).to_string(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    };
    let noun = if labels.len() > 1 { "beams" } else { "beam" };
    format!("{list} {noun}")
}

#[cfg(test)]
mod prose_tests {
    #[test]
    fn beams_are_named_as_a_sentence_names_them() {
        assert_eq!(super::beams_named(&["cantilever"]), "cantilever beam");
        assert_eq!(super::beams_named(&["a", "b"]), "a and b beams");
        assert_eq!(super::beams_named(&["a", "b", "c"]), "a, b and c beams");
    }
}
