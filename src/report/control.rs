//! The report's section "A controller that can be built": on the three paper beams,
//! feedback designs with a 6 dB gain margin (twice every gain is still stable) beside
//! the passive beam and the open-loop ideal strategies, and where plain point-sensor
//! rate feedback fails.

use super::{Context, Out};
use crate::evaluate::{Evaluator, EvaluatorOptions};
use acld_control::{ClosedLoop, Feedback, HostDamping, PoleKind, Sensor};
use acld_core::{scenarios, Layout};
use std::f64::consts::PI;
use std::fmt::Write as _;

/// The paper's beams: scenario, label, point sensor position.
const BEAMS: [(&str, &str, f64); 3] = [
    ("paper-ss", "simply supported", 0.5),
    ("paper-clamped", "clamped-clamped", 0.5),
    ("paper-cantilever", "cantilever", 1.0),
];

/// Gain factors scanned for the stability boundary: 1e-3 to 1e10, 4 a decade.
fn scan() -> impl Iterator<Item = f64> {
    (0..=52).map(|i| 10f64.powf(-3.0 + 0.25 * i as f64))
}

struct Design {
    what: &'static str,
    law: String,
    margin: String,
    f1: f64,
    eta1: f64,
    peak_db: f64,
    /// The verdict of every pole on the refined models (elements at 20 and 40).
    refined: String,
}

fn err(e: acld_control::ControlError) -> String {
    e.to_string()
}

fn stable(cl: &ClosedLoop, g: f64) -> Result<bool, String> {
    cl.is_stable(g).map_err(err)
}

/// The first gain factor at which the loop loses stability (bisected to 1e-4), if
/// within the scan.
fn boundary(cl: &ClosedLoop) -> Result<Option<f64>, String> {
    let mut lo = 0.0;
    for g in scan() {
        if !stable(cl, g)? {
            let mut hi = g;
            while hi - lo > 1e-4 * hi {
                let mid = 0.5 * (lo + hi);
                if stable(cl, mid)? {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            return Ok(Some(hi));
        }
        lo = g;
    }
    Ok(None)
}

fn peak_ke_db(cl: &ClosedLoop, band: (f64, f64)) -> Result<f64, String> {
    let mut ws = cl.model.workspace();
    let mut peak = f64::NEG_INFINITY;
    for i in 0..=200 {
        let f = band.0 + (band.1 - band.0) * i as f64 / 200.0;
        let w = 2.0 * PI * f;
        let (q, _) = cl.frequency_response(w, &mut ws).map_err(err)?;
        peak = peak.max(10.0 * (cl.model.kinetic_energy(w, &q) / 1e-12).log10());
    }
    Ok(peak)
}

/// The best design of a law, either sign: among the gains up to half the stability
/// boundary (a gain margin of 6 dB or more), the one that damps the first mode most.
fn design(
    layout: &Layout,
    what: &'static str,
    make: &dyn Fn(f64) -> Feedback,
    unit: &str,
    band: (f64, f64),
) -> Result<Design, String> {
    let mut best: Option<(f64, f64, Option<f64>, f64, f64)> = None;
    for sign in [1.0, -1.0] {
        let cl = ClosedLoop::new(layout, make(sign), HostDamping::Reject).map_err(err)?;
        let b = boundary(&cl)?;
        let top = b.map_or(1e10, |b| 0.5 * b);
        let gains = (0..=26)
            .map(|i| 10f64.powf(-3.0 + 0.5 * i as f64))
            .filter(|&g| g < top)
            .chain([top]);
        for g in gains {
            if !stable(&cl, g)? {
                continue;
            }
            if let Some(first) = cl.modes(g).map_err(err)?.first() {
                if best.is_none_or(|x| first.loss_factor > x.4) {
                    best = Some((sign * g, sign, b, first.freq_hz, first.loss_factor));
                }
            }
        }
    }
    let (g, sign, b, f1, eta1) = best.ok_or_else(|| format!("{what}: no stable design"))?;
    let gained = ClosedLoop::new(layout, make(g), HostDamping::Reject).map_err(err)?;
    // The 12/12 modes certify only what they resolve: every pole of the refined
    // models too, as `acld tune` checks its designs.
    let mut refined = Vec::new();
    for l in acld_control::tuning::refined_layouts(layout).map_err(err)? {
        let n = l.scenario().discretization.elements;
        let cl = ClosedLoop::new(&l, make(g), HostDamping::Reject).map_err(err)?;
        let poles = cl.eigenvalues(1.0).map_err(err)?;
        let v = acld_control::Stability::of(poles.iter().copied());
        refined.push(if v.stable {
            format!("{n}: stable")
        } else {
            let low = poles
                .iter()
                .filter(|p| v.is_unstable(p.re))
                .map(|p| p.norm() / (2.0 * PI))
                .fold(f64::INFINITY, f64::min);
            format!(
                "{n}: **unstable** ({} poles, the lowest at {low:.0} Hz)",
                v.unstable
            )
        });
    }
    Ok(Design {
        what,
        law: format!("{g:.4e} {unit}"),
        margin: match b {
            Some(b) => format!("{:.1} dB", 20.0 * (b / (sign * g)).log10()),
            None => format!("> {:.1} dB", 20.0 * (1e10 / (sign * g)).log10()),
        },
        f1,
        eta1,
        peak_db: peak_ke_db(&gained, band)?,
        refined: refined.join("; "),
    })
}

/// The section's markdown: with `reproduce` (the paper beams) and
/// `Sections::control` on (the default).
pub fn section(ctx: &Context, _out: &mut Out) -> Result<String, String> {
    if !ctx.reproduce || !ctx.opts.sections.control {
        return Ok(String::new());
    }
    let mut md = String::from("\n## A controller that can be built\n\n");
    md.push_str(
        "Feedback from a sensor instead of the ideal, frequency-by-frequency voltage. Each \
         design takes, of either sign, the gain (half-decade steps up to half the \
         stability boundary: a gain margin of 6 dB or more) that damps the first mode \
         most; \"> x dB\" where no boundary was found up to 1e10. Poles come from the GHM time-domain realization (12/12 modes); the peak \
         kinetic energy over 0.5 to 1.5 f1 (1 Pa) from the closed-loop frequency response \
         with the scenario's modulus, beside the passive beam and the open-loop ideal \
         strategies (max loss factor, min kinetic energy), which need the load known in \
         advance. The last column is the verdict of every pole of the same design on \
         the finite elements (20 and 40 of order 8), which the 12/12 modes do not \
         resolve: a design unstable there is certified only below what the modes \
         resolve.\n\n",
    );
    let ss = scenarios::builtin(BEAMS[0].0).map_err(|e| e.to_string())?;
    md.push_str(
        &super::ghm::statement(&ss.patches[0].viscoelastic.modulus, 1.0, 1e4).unwrap_or_default(),
    );
    for (name, label, xs) in BEAMS {
        let layout = Layout::new(scenarios::builtin(name).map_err(|e| e.to_string())?)
            .and_then(|l| crate::accuracy::on_assumed_modes(&l))
            .map_err(|e| e.to_string())?;
        let np = layout.patches().len();
        let passive = ClosedLoop::new(
            &layout,
            Feedback::common(np, Sensor::Point { xi: xs }, 0.0, 0.0),
            HostDamping::Reject,
        )
        .map_err(err)?;
        let m0 = passive.modes(0.0).map_err(err)?;
        let Some(p1) = m0.first() else { continue };
        let f1 = p1.freq_hz;
        let f2 = m0.get(1).map_or(3.0 * f1, |m| m.freq_hz);
        let band = (0.5 * f1, 1.5 * f1);
        let extension = |kd: f64| {
            let mut fb = Feedback::common(np, Sensor::Extension { patch: 0 }, 0.0, kd);
            for (k, l) in fb.loops.iter_mut().enumerate() {
                l.sensor = Sensor::Extension { patch: k };
            }
            fb
        };
        let point_pd = |kp: f64, kd: f64| Feedback::common(np, Sensor::Point { xi: xs }, kp, kd);
        let cutoff = 0.5 * (f1 + f2);
        let designs = [
            design(
                &layout,
                "displacement feedback, point sensor",
                &|g| point_pd(g, 0.0),
                "V/m",
                band,
            )?,
            design(
                &layout,
                "rate feedback, collocated (own extension)",
                &extension,
                "V s/m",
                band,
            )?,
            design(
                &layout,
                "rate feedback, point sensor, low-pass",
                &|g| {
                    let mut fb = point_pd(0.0, g);
                    fb.cutoff_hz = Some(cutoff);
                    fb
                },
                "V s/m",
                band,
            )?,
        ];
        // The open-loop strategies' peaks over the same band.
        let eval = Evaluator::new(
            &layout,
            EvaluatorOptions {
                sound_power: false,
                ..Default::default()
            },
        )
        .map_err(|e| e.to_string())?;
        let eval = if cfg!(feature = "multi") {
            eval.with_strategies(&[acld_core::Objective::KineticEnergy])
                .map_err(|e| e.to_string())?
        } else {
            eval
        };
        let (mut pas, mut max, mut min_ke) =
            (f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
        for i in 0..=200 {
            let f = band.0 + (band.1 - band.0) * i as f64 / 200.0;
            let r = eval.evaluate(f).map_err(|e| e.to_string())?;
            pas = pas.max(r.strategies.passive().kinetic_energy_db);
            if let Some(m) = r.max() {
                max = max.max(m.kinetic_energy_db);
            }
            if let Some(m) = r.strategies.result("min_ke") {
                min_ke = min_ke.max(m.kinetic_energy_db);
            }
        }
        let _ = writeln!(
            md,
            "### {label} beam (sensor at xi = {xs})\n\n| design | gain | gain margin | f1 (Hz) | loss factor 1 | peak KE (dB re 1e-12 J) | every pole on elements |\n|---|---|---|---|---|---|---|"
        );
        let _ = writeln!(
            md,
            "| passive | 0 | | {:.3} | {:.4} | {pas:.2} | |",
            f1, p1.loss_factor
        );
        for d in &designs {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {:.3} | {:.4} | {:.2} | {} |",
                d.what, d.law, d.margin, d.f1, d.eta1, d.peak_db, d.refined
            );
        }
        let _ = writeln!(
            md,
            "| ideal: max loss factor (open loop) | | | | | {max:.2} | |"
        );
        if min_ke.is_finite() {
            let _ = writeln!(
                md,
                "| ideal: min kinetic energy (open loop) | | | | | {min_ke:.2} | |"
            );
        }
        let _ = writeln!(
            md,
            "\nThe low-pass of the third design is at {cutoff:.1} Hz, between the first two modes."
        );
        // Plain point-sensor rate feedback: where it fails and which pole crosses.
        for sign in [1.0, -1.0] {
            let cl =
                ClosedLoop::new(&layout, point_pd(0.0, sign), HostDamping::Reject).map_err(err)?;
            let top = cl.resolves_to_hz().map_err(err)?;
            match boundary(&cl)? {
                Some(b) => {
                    // At the boundary the pole that crosses has the largest real part.
                    let poles = cl.poles(b).map_err(err)?;
                    if let Some(p) = poles
                        .iter()
                        .filter(|p| p.im >= 0.0)
                        .max_by(|a, c| a.re.total_cmp(&c.re))
                    {
                        let kind = match p.kind {
                            PoleKind::Flexural => "a flexural mode",
                            PoleKind::Axial => "a constraining-layer axial mode",
                            PoleKind::Dissipation => "a GHM relaxation",
                            _ => "a pole",
                        };
                        let _ = writeln!(
                            md,
                            "Plain rate feedback from the point sensor, KD {} 0: unstable from KD = {:+.4} V s/m; the pole with the largest real part there is {kind} at {:.1} Hz{}.",
                            if sign > 0.0 { ">" } else { "<" },
                            sign * b,
                            p.freq_hz(),
                            if p.freq_hz() > top {
                                format!(", above the {top:.0} Hz the model resolves: the boundary is the truncation's, not the beam's")
                            } else {
                                String::new()
                            }
                        );
                    }
                }
                None => {
                    let _ = writeln!(md, "Plain rate feedback from the point sensor, KD of sign {sign:+}: stable to 1e10.");
                }
            }
        }
        md.push('\n');
    }
    md.push_str(
        "Displacement (proportional) feedback acts like a stiffer, more sheared core: it \
         moves the first mode and raises its loss factor with no phase to lose, so its \
         stable range is wide. Derivative feedback adds damping directly but, from a \
         point sensor, drives the high modes the core barely damps; the collocated \
         extension or a low-pass keeps it stable.\n",
    );
    Ok(md)
}
