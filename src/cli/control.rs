//! `acld control`: feedback from one sensor, closed-loop poles, margins, and the
//! closed-loop response; with --out, a sweep CSV and SVG figures (acld-report's
//! [`Figure`]).

use super::args::ModelArgs;
use super::commands::state_space_layout;
use acld::core::error::readable;
use acld::core::Layout;
use acld::evaluate::{Evaluator, EvaluatorOptions};
use acld_control::{ClosedLoop, HostDamping, PoleKind};
use acld_report::plots::{colors, render, Dash, Figure, Line, Points, YScale};
use clap::Args;
use num_complex::Complex64 as c64;
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Arguments of `acld control`.
#[derive(Args, Debug)]
pub struct ControlArgs {
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    law: super::simulate::LawArgs,
    /// The closed-loop response at this frequency (Hz), with the scenario's own modulus.
    #[arg(long = "freq", value_name = "HZ", allow_negative_numbers = true)]
    freq_hz: Option<f64>,
    /// Print JSON. `stable` is the verdict of every pole: none with a real part above
    /// `stability_tolerance` (rad/s), 1e-13 of the largest |lambda|, the eigenvalues'
    /// rounding (a real part within it is zero: an undamped pole). Poles above
    /// `resolves_to_hz` are the discretization's: `stable_in_resolved_band` is the
    /// verdict without them, `stable_decided_by_unresolved_poles` says `stable` is
    /// false from them alone.
    #[arg(long)]
    json: bool,
    /// Sweep: first frequency (Hz).
    #[arg(long, value_name = "HZ", requires = "out")]
    from: Option<f64>,
    /// Sweep: last frequency (Hz).
    #[arg(long, value_name = "HZ", requires = "out")]
    to: Option<f64>,
    /// Sweep: number of log-spaced frequencies.
    #[arg(long, value_name = "N", requires = "out", default_value_t = 400)]
    points: usize,
    /// Output directory for control.csv, loop.csv, root_locus.csv and the SVG figures.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

fn build(args: &ControlArgs, layout: &Layout) -> Result<ClosedLoop, String> {
    let table = super::simulate::control_table(&args.model.scenario)?;
    let fb = super::simulate::feedback(&args.law, table, layout.patches().len())?;
    ClosedLoop::new(layout, fb, HostDamping::Reject).map_err(|e| e.to_string())
}

fn energy_db(e: f64) -> f64 {
    10.0 * (e / 1e-12).log10()
}

/// Runs `acld control`.
pub fn run(args: &ControlArgs) -> Result<(), String> {
    let layout = state_space_layout(&args.model, "control")?;
    if let Some(f) = args.freq_hz {
        acld::core::layout::check_frequency("--freq", f).map_err(|e| e.to_string())?;
    }
    let sweep_hz = match &args.out {
        Some(dir) => Some(sweep_band(args, &layout, dir)?),
        None => None,
    };
    // The sweep's files go into a staging directory inside --out and into it only
    // when all are written (see `acld::output::StagedDir`).
    let stage = match &args.out {
        Some(dir) => {
            let stage = acld::output::StagedDir::begin(dir)
                .map_err(|e| format!("cannot write into {}: {e}", dir.display()))?;
            for n in stage.notes() {
                eprintln!("{n}");
            }
            Some(stage)
        }
        None => None,
    };
    let cl = build(args, &layout)?;
    let err = |e: acld_control::ControlError| e.to_string();
    let poles = cl.poles(1.0).map_err(err)?;
    // The rounding-aware rule of acld-control: an undamped pole (eta_b = 0, a mode the
    // core barely strains) does not decide the verdict.
    let verdict = acld_control::Stability::of(poles.iter().map(|p| c64::new(p.re, p.im)));
    let (max_re, stable, marginal) = (verdict.max_real_part, verdict.stable, verdict.marginal());
    let modes = cl.modes(1.0).map_err(err)?;
    let resolves = cl.resolves_to_hz().map_err(err)?;
    let band = acld_control::Stability::split(poles.iter().map(|p| c64::new(p.re, p.im)), resolves);
    // One shared sensor: the scalar loop; several: the characteristic loci of the
    // loop transfer matrix, a common factor on every gain (acld_control::loci).
    let margins = if cl.feedback.single_sensor() {
        cl.margins().map_err(err)?
    } else {
        cl.margins_of_loci().map_err(err)?
    };
    let at = match args.freq_hz {
        Some(f) => {
            let mut ws = cl.model.workspace();
            let w = 2.0 * PI * f;
            let (q, v) = cl.frequency_response(w, &mut ws).map_err(err)?;
            Some((f, energy_db(cl.model.kinetic_energy(w, &q)), v))
        }
        None => None,
    };
    let gm = margins.gain_margin_db;
    let pm = margins.phase_margin_deg;
    if args.json {
        let mut doc = serde_json::json!({
            "stable": stable,
            "max_real_part": max_re,
            "gain_margin_db": gm,
            "phase_margin_deg": pm,
            "closed_loop_modes": modes.iter().map(|m| serde_json::json!({
                "freq_hz": m.freq_hz, "loss_factor": m.loss_factor
            })).collect::<Vec<_>>(),
        });
        if let Some((f, ke, v)) = &at {
            doc["at"] = serde_json::json!({
                "freq_hz": f,
                "kinetic_energy_db": ke,
                "voltages": v.iter().map(|x| serde_json::json!({"re": x.re, "im": x.im, "abs": x.norm()})).collect::<Vec<_>>(),
            });
        }
        doc["resolves_to_hz"] = serde_json::json!(resolves);
        // The verdict of the poles the model resolves, and what lies above apart.
        doc["stable_in_resolved_band"] = serde_json::json!(band.stable);
        doc["max_real_part_in_resolved_band"] = serde_json::json!(band.max_real_part);
        doc["unresolved_unstable_poles"] = serde_json::json!(band.unresolved_unstable);
        doc["lowest_unresolved_unstable_hz"] =
            serde_json::json!(band.lowest_unresolved_unstable_hz);
        // The margins are read over crossings up to margins_to_hz.
        doc["margins_to_hz"] = serde_json::json!(margins.band_to_hz);
        doc["unresolved_crossings"] = serde_json::json!(margins.unresolved);
        // The verdicts' tolerance: a real part at or below it is zero to rounding.
        doc["stability_tolerance"] = serde_json::json!(verdict.rounding);
        // `stable` is false only from poles above resolves_to_hz (mesh modes): a
        // refined mesh may say otherwise.
        doc["stable_decided_by_unresolved_poles"] = serde_json::json!(!stable && band.stable);
        doc["undamped_poles_hz"] = serde_json::json!(verdict
            .undamped
            .iter()
            .map(|l| l.norm() / (2.0 * PI))
            .collect::<Vec<_>>());
        println!(
            "{}",
            serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())?
        );
    } else {
        println!("{}", super::simulate::describe(&cl.feedback));
        println!(
            "realization: {} states (GHM, ranks of K_G {:?}); eta_b = 0",
            cl.realization.n_states(),
            cl.realization.ranks
        );
        println!(
            "stable: {stable} (largest real part {max_re:.6e} rad/s{}; tolerance {:.3e} rad/s, 1e-13 of the largest |lambda|); the model is converged up to {resolves:.1} Hz (the frequency-domain resolution rule): a verdict that rests on higher poles is not to be trusted",
            if marginal {
                ", zero to rounding: an undamped pole"
            } else {
                ""
            },
            verdict.rounding
        );
        if !band.stable || band.unresolved_unstable > 0 {
            println!(
                "  below {resolves:.1} Hz: stable {} (largest real part {:.6e} rad/s); above: {} in the right half-plane{}",
                band.stable,
                band.max_real_part,
                super::commands::plural(band.unresolved_unstable, "pole"),
                band.lowest_unresolved_unstable_hz
                    .map_or(String::new(), |f| format!(", the lowest at {f:.0} Hz (not resolved)"))
            );
        }
        if band.unresolved_unstable > 0 {
            println!(
                "  the poles above {resolves:.1} Hz are the discretization's (mesh or highest retained modes): the verdict there needs a refined mesh (a larger --elements, or --accuracy) to be trusted{}",
                if band.stable {
                    "; `stable: false` rests on them alone"
                } else {
                    ""
                }
            );
        }
        let m = &margins;
        println!(
            "gain margin: {}; phase margin: {} (crossings up to {:.1} Hz{})",
            gm.map_or("none (never crosses)".into(), |g| format!("{g:.2} dB")),
            acld_control::phase_margin_text(pm),
            m.band_to_hz,
            if cl.feedback.single_sensor() {
                ""
            } else {
                "; several loops: a common factor on every gain, from the characteristic loci of the loop transfer matrix"
            }
        );
        if m.unresolved.crossings > 0 {
            println!(
                "  above it: {} crossings from {:.0} Hz (gain margin {}, phase margin {}): not resolved, not trusted either way",
                m.unresolved.crossings,
                m.unresolved.lowest_hz.unwrap_or(f64::NAN),
                m.unresolved
                    .gain_margin_db
                    .map_or("none".into(), |g| format!("{g:.2} dB")),
                acld_control::phase_margin_text(m.unresolved.phase_margin_deg)
            );
        }
        if let Some(p) = poles
            .iter()
            .filter(|p| p.im >= 0.0)
            .max_by(|a, b| a.re.total_cmp(&b.re))
        {
            println!(
                "least damped pole: {:.6e} {:+.6e} j rad/s ({:.1} Hz, {:?})",
                p.re,
                p.im,
                p.freq_hz(),
                p.kind
            );
        }
        println!("closed-loop flexural modes:");
        for m in &modes {
            println!("  {:>12.4} Hz  loss factor {:.5}", m.freq_hz, m.loss_factor);
        }
        if let Some((f, ke, v)) = &at {
            println!("at {f} Hz: kinetic energy {ke:.2} dB re 1e-12 J");
            for (k, x) in v.iter().enumerate() {
                println!(
                    "  V{} = {:.4} V at {:.1} deg",
                    k + 1,
                    x.norm(),
                    x.arg().to_degrees()
                );
            }
        }
    }
    if let (Some(dir), Some(band), Some(stage)) = (&args.out, sweep_hz, stage) {
        sweep(args, &cl, &layout, stage.path(), band).map_err(|e| stage.final_text(&e))?;
        let files = stage
            .staged_files()
            .and_then(|files| stage.commit(&files))
            .map_err(|e| format!("cannot write into {}: {e}", dir.display()))?;
        eprintln!(
            "wrote {} (control.csv, root_locus.csv and figures) to {}",
            super::commands::plural(files.len(), "file"),
            dir.display()
        );
    }
    Ok(())
}

/// The band of `--out`'s sweep, checked (then the directory made, by the caller)
/// before the loop is built, so a bad flag or path costs nothing and prints no
/// half report.
fn sweep_band(args: &ControlArgs, layout: &Layout, _dir: &Path) -> Result<(f64, f64), String> {
    let from = args.from.unwrap_or(layout.scenario().sweep.from_hz);
    let to = args.to.unwrap_or(layout.scenario().sweep.to_hz);
    for (flag, f) in [("--from", from), ("--to", to)] {
        acld::core::layout::check_frequency(flag, f).map_err(|e| e.to_string())?;
    }
    if from >= to || !(2..=100_000).contains(&args.points) {
        return Err(format!(
            "invalid input: `--from`/`--to`/`--points` = {}/{}/{}; allowed: from < to, 2 to 100000 points",
            readable(from),
            readable(to),
            args.points
        ));
    }
    Ok((from, to))
}

fn sweep(
    args: &ControlArgs,
    cl: &ClosedLoop,
    layout: &Layout,
    dir: &Path,
    (from, to): (f64, f64),
) -> Result<(), String> {
    let err = |e: acld_control::ControlError| e.to_string();
    // The open-loop strategies beside the loop: passive, max and (with `multi`) the
    // minimizers of the kinetic energy and of the sound power.
    use acld::strategies::Objective;
    let extras: &[Objective] = if cfg!(feature = "multi") {
        &[Objective::KineticEnergy, Objective::SoundPower]
    } else {
        &[]
    };
    let evaluator = Evaluator::new(layout, EvaluatorOptions::default())?
        .with_strategies(extras)
        .map_err(|e| e.to_string())?;
    let np = layout.patches().len();
    let mut csv = String::from("freq_hz,closed_loop_ke_db,passive_ke_db,max_ke_db");
    for k in 1..=np {
        let _ = write!(csv, ",v{k}_abs_v");
    }
    csv.push_str(
        ",closed_loop_power_db,passive_power_db,max_power_db,min_ke_ke_db,min_power_power_db",
    );
    // Added after the first columns (a contract): the loss factors (Eq. 20) of the
    // loop and of the open-loop strategies, and the paper's rule (Eq. 23).
    csv.push_str(
        ",closed_loop_loss_factor,passive_loss_factor,paper_loss_factor,max_loss_factor,paper_ke_db,paper_power_db\n",
    );
    let mut ws = cl.model.workspace();
    let mut rws = cl.model.radiation_workspace();
    let mut ke = (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut pw = (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let cell = |x: Option<f64>| {
        x.filter(|v| v.is_finite())
            .map_or(String::new(), |m| m.to_string())
    };
    for i in 0..args.points {
        let f = from * (to / from).powf(i as f64 / (args.points - 1) as f64);
        let w = 2.0 * PI * f;
        let (q, v) = cl.frequency_response(w, &mut ws).map_err(err)?;
        let closed = energy_db(cl.model.kinetic_energy(w, &q));
        // Eq. 20 of the closed loop's own response (the workspace holds its solve at w).
        let closed_eta = cl.model.loss_factor(ws.response(), &q);
        let point = evaluator.evaluate(f).map_err(|e| e.to_string())?;
        let passive = point.strategies.passive().kinetic_energy_db;
        let max = point.max().map(|m| m.kinetic_energy_db);
        let _ = write!(
            csv,
            "{f},{closed},{passive},{}",
            max.map_or(String::new(), |m| m.to_string())
        );
        for x in &v {
            let _ = write!(csv, ",{}", x.norm());
        }
        cl.model.prepare_radiation(w, &mut rws);
        let closed_power = 10.0 * (cl.model.sound_power(&rws, &q) / 1e-12).log10();
        let passive_power = point.strategies.passive().sound_power_db;
        let max_power = point.max().and_then(|m| m.sound_power_db);
        let min_ke = point
            .strategies
            .result("min_ke")
            .map(|m| m.kinetic_energy_db);
        let min_power = point
            .strategies
            .result("min_power")
            .and_then(|m| m.sound_power_db);
        let paper = point.strategies.result("paper");
        let _ = writeln!(
            csv,
            ",{closed_power},{},{},{},{},{},{},{},{},{},{}",
            cell(passive_power),
            cell(max_power),
            cell(min_ke),
            cell(min_power),
            cell(Some(closed_eta)),
            cell(Some(point.strategies.passive().loss_factor)),
            cell(paper.map(|p| p.loss_factor)),
            cell(point.max().map(|m| m.loss_factor)),
            cell(paper.map(|p| p.kinetic_energy_db)),
            cell(paper.and_then(|p| p.sound_power_db)),
        );
        if let Some(p) = paper {
            ke.4.push((f, p.kinetic_energy_db));
            if let Some(x) = p.sound_power_db.filter(|x| x.is_finite()) {
                pw.4.push((f, x));
            }
        }
        ke.0.push((f, closed));
        ke.1.push((f, passive));
        if let Some(m) = max {
            ke.2.push((f, m));
        }
        if let Some(m) = min_ke {
            ke.3.push((f, m));
        }
        pw.0.push((f, closed_power));
        for (series, x) in [
            (&mut pw.1, passive_power),
            (&mut pw.2, max_power),
            (&mut pw.3, min_power),
        ] {
            if let Some(x) = x.filter(|x| x.is_finite()) {
                series.push((f, x));
            }
        }
    }
    write(dir, "control.csv", csv.as_bytes())?;
    let mut figures = vec![];
    figures.push((
        "control_ke.svg",
        line_figure(
            "Host kinetic energy: closed loop against open-loop strategies",
            "frequency (Hz)",
            "kinetic energy (dB re 1e-12 J)",
            true,
            &[
                ("closed loop", ke.0.clone()),
                ("passive", ke.1.clone()),
                ("max loss factor (ideal)", ke.2.clone()),
                ("min kinetic energy (ideal)", ke.3.clone()),
                ("paper's rule (ideal)", ke.4.clone()),
            ],
        )?,
    ));
    figures.push((
        "control_power.svg",
        line_figure(
            "Radiated sound power: closed loop against open-loop strategies",
            "frequency (Hz)",
            "sound power (dB re 1e-12 W)",
            true,
            &[
                ("closed loop", pw.0.clone()),
                ("passive", pw.1.clone()),
                ("max loss factor (ideal)", pw.2.clone()),
                ("min sound power (ideal)", pw.3.clone()),
                ("paper's rule (ideal)", pw.4.clone()),
            ],
        )?,
    ));
    let top_hz = cl.resolves_to_hz().map_err(err)?;
    if cl.feedback.single_sensor() {
        let curve = cl.loop_curve().map_err(err)?;
        let mut lc = String::from("freq_hz,loop_re,loop_im,loop_abs_db,loop_phase_deg\n");
        for (w, l) in &curve {
            let _ = writeln!(
                lc,
                "{},{},{},{},{}",
                w / (2.0 * PI),
                l.re,
                l.im,
                20.0 * l.norm().log10(),
                l.arg().to_degrees()
            );
        }
        write(dir, "loop.csv", lc.as_bytes())?;
        let band: Vec<&(f64, c64)> = curve
            .iter()
            .filter(|(w, l)| *w >= 2.0 * PI * from && *w <= 2.0 * PI * to && l.norm() > 0.0)
            .collect();
        figures.push((
            "loop_bode.svg",
            line_figure(
                "Loop transfer function |L(j w)|",
                "frequency (Hz)",
                "|L| (dB)",
                true,
                &[(
                    "|L|",
                    band.iter()
                        .map(|(w, l)| (w / (2.0 * PI), 20.0 * l.norm().log10()))
                        .collect(),
                )],
            )?,
        ));
        figures.push((
            "loop_phase.svg",
            line_figure(
                "Loop transfer function arg L(j w)",
                "frequency (Hz)",
                "phase (deg)",
                true,
                &[(
                    "arg L",
                    band.iter()
                        .map(|(w, l)| (w / (2.0 * PI), l.arg().to_degrees()))
                        .collect(),
                )],
            )?,
        ));
        figures.push(("nyquist.svg", nyquist_figure(&[curve], top_hz)?));
    } else {
        // Several loops: the characteristic loci of the loop transfer matrix.
        let loci = cl.characteristic_loci().map_err(err)?;
        let n = loci.first().map_or(0, |c| c.1.len());
        let curves: Vec<Vec<(f64, c64)>> = (0..n)
            .map(|i| loci.iter().map(|(w, ls)| (*w, ls[i])).collect())
            .collect();
        figures.push(("nyquist.svg", nyquist_figure(&curves, top_hz)?));
    }
    // Root locus: the gains times 0 to 2, flexural poles within the resolved band.
    let gains: Vec<f64> = (0..=40).map(|i| i as f64 / 20.0).collect();
    let mut rl = String::from("gain_factor,re,im,freq_hz,loss_factor,kind\n");
    let mut pts = Vec::new();
    let top = cl.resolves_to_hz().map_err(err)?;
    for &g in &gains {
        for p in cl.poles(g).map_err(err)? {
            if p.im > 0.0 && p.freq_hz() <= 1.05 * top {
                let _ = writeln!(
                    rl,
                    "{g},{},{},{},{},{:?}",
                    p.re,
                    p.im,
                    p.freq_hz(),
                    p.loss_factor(),
                    p.kind
                );
                if p.kind == PoleKind::Flexural {
                    pts.push((g, p.re, p.im / (2.0 * PI)));
                }
            }
        }
    }
    write(dir, "root_locus.csv", rl.as_bytes())?;
    figures.push(("root_locus.svg", root_locus_figure(&pts)?));
    for (name, svg) in figures {
        write(dir, name, svg.as_bytes())?;
    }
    Ok(())
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> Result<(), String> {
    let p = dir.join(name);
    acld::sweep::write_atomic(&p, bytes).map_err(|e| format!("cannot write {}: {e}", p.display()))
}

fn bounds(series: &[(&str, Vec<(f64, f64)>)]) -> (f64, f64, f64, f64) {
    let mut b = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (_, s) in series {
        for &(x, y) in s {
            if x.is_finite() && y.is_finite() {
                b = (b.0.min(x), b.1.max(x), b.2.min(y), b.3.max(y));
            }
        }
    }
    if !(b.0.is_finite() && b.2.is_finite()) {
        b = (1.0, 10.0, 0.0, 1.0);
    }
    if b.0.partial_cmp(&b.1) != Some(std::cmp::Ordering::Less) {
        b.1 = b.0 + 1.0;
    }
    if b.2.partial_cmp(&b.3) != Some(std::cmp::Ordering::Less) {
        b.3 = b.2 + 1.0;
    }
    let pad = 0.05 * (b.3 - b.2).max(1e-12);
    (b.0, b.1, b.2 - pad, b.3 + pad)
}

/// Curves on linear y (log x for the frequency axes), the ranges of [`bounds`].
fn line_figure(
    title: &str,
    xl: &str,
    yl: &str,
    logx: bool,
    series: &[(&str, Vec<(f64, f64)>)],
) -> Result<String, String> {
    let (mut x0, mut x1, y0, y1) = bounds(series);
    if logx && x0 > 0.0 {
        // Whole decades, so that both ends of a log axis carry a label.
        x0 = 10f64.powf((x0.log10() + 1e-9).floor());
        x1 = 10f64.powf((x1.log10() - 1e-9).ceil()).max(10.0 * x0);
    }
    let mut f = Figure::new(title, xl, yl, YScale::Linear);
    f.x_log = logx;
    f.x_range = Some((x0, x1));
    f.y_range = Some((y0, y1));
    let palette = [
        colors::PAPER,
        colors::PASSIVE,
        colors::MAX,
        colors::OTHER,
        colors::BARE,
    ];
    let dashes = [
        Dash::Solid,
        Dash::Dashed,
        Dash::Dotted,
        Dash::LongDash,
        Dash::Dashed,
    ];
    for (i, (name, s)) in series.iter().enumerate() {
        f.lines.push(Line {
            label: name.to_string(),
            points: s.iter().map(|&(x, y)| (x, Some(y))).collect(),
            color: palette[i % palette.len()],
            dash: dashes[i % dashes.len()],
            width: 2,
        });
    }
    render(&f).map_err(|e| format!("figure {title}: {e}"))
}

/// Dots on a log y axis (the root locus), x spanning 0.
/// The root locus of `(gain factor, Re lambda, Im lambda / 2 pi)` points: the path, with
/// its open-loop end (factor 0) and the design (factor 1) marked, so the direction the
/// poles travel can be read.
fn root_locus_figure(pts: &[(f64, f64, f64)]) -> Result<String, String> {
    let title = "Root locus: flexural poles, gains x 0 to 2";
    let xy: Vec<(f64, f64)> = pts.iter().map(|p| (p.1, p.2)).collect();
    let at = |g: f64| -> Vec<(f64, f64)> {
        pts.iter()
            .filter(|p| p.0 == g)
            .map(|p| (p.1, p.2))
            .collect()
    };
    let (x0, x1, _, y1) = bounds(&[("", xy.clone())]);
    let y0 = xy
        .iter()
        .map(|p| p.1)
        .fold(f64::INFINITY, f64::min)
        .max(1e-6)
        / 1.5;
    let mut f = Figure::new(
        title,
        "Re lambda (rad/s)",
        "Im lambda / 2 pi (Hz)",
        YScale::Log,
    );
    // A margin on the left so the most damped poles do not sit on the axis.
    f.x_range = Some((
        x0.min(0.0) - 0.03 * (x1.max(0.0) - x0.min(0.0)),
        x1.max(0.0) + 1e-9,
    ));
    // Room above the highest pole for the legend (drawn top right).
    f.y_range = Some((y0.max(1e-3), y1 * 8.0));
    f.points.push(Points {
        label: "gains x 0 to 2".into(),
        points: xy,
        color: colors::BARE,
        radius: 1,
    });
    f.points.push(Points {
        label: "x 0 (open loop)".into(),
        points: at(0.0),
        color: colors::PASSIVE,
        radius: 4,
    });
    f.points.push(Points {
        label: "x 1 (the design)".into(),
        points: at(1.0),
        color: colors::PAPER,
        radius: 4,
    });
    render(&f).map_err(|e| format!("figure {title}: {e}"))
}

/// The log-polar radius of `|L|`: `log10 |L|` from -2 (the centre) to 2 (twice the
/// unit circle, where it is clipped), so `|L| = 1` is the unit circle and -1 stays
/// at -1 whatever the loop's range.
fn log_polar(l: c64) -> (f64, f64) {
    let r = ((l.norm().log10() + 2.0) / 2.0).clamp(0.0, 2.0);
    let r = if r.is_finite() { r } else { 0.0 };
    let a = l.arg();
    (r * a.cos(), r * a.sin())
}

/// The Nyquist figure of one loop or of the characteristic loci of several, over the
/// band the model resolves only (the mesh's own loops above it are not the beam's),
/// in the log-polar view of [`log_polar`], -1 marked.
fn nyquist_figure(curves: &[Vec<(f64, c64)>], top_hz: f64) -> Result<String, String> {
    let top = 2.0 * PI * top_hz;
    let title = format!(
        "Nyquist of {} to {top_hz:.0} Hz (resolved band only); log-polar r = (log10|L| + 2)/2",
        if curves.len() > 1 {
            "the loci of L"
        } else {
            "L"
        }
    );
    let mut f = Figure::new(&title, "Re (log-polar)", "Im (log-polar)", YScale::Linear);
    // About equal scales on the 960 x 560 canvas.
    f.x_range = Some((-3.6, 3.6));
    f.y_range = Some((-2.2, 2.2));
    let circle = |rho: f64| -> Vec<(f64, Option<f64>)> {
        (0..=180)
            .map(|i| {
                let t = 2.0 * PI * i as f64 / 180.0;
                (rho * t.cos(), Some(rho * t.sin()))
            })
            .collect()
    };
    for (rho, label, dash) in [
        (1.0, "|L| = 1", Dash::Dashed),
        (0.5, "|L| = 0.1", Dash::Dotted),
        (1.5, "|L| = 10", Dash::Dotted),
        (2.0, "|L| >= 100 (clipped)", Dash::LongDash),
    ] {
        f.lines.push(Line {
            label: label.into(),
            points: circle(rho),
            color: colors::BARE,
            dash,
            width: 1,
        });
    }
    let palette = [colors::PAPER, colors::PASSIVE, colors::MAX, colors::OTHER];
    for (i, c) in curves.iter().enumerate() {
        let band: Vec<(f64, f64)> = c
            .iter()
            .filter(|(w, _)| *w <= top)
            .map(|(_, l)| log_polar(*l))
            .collect();
        let name = if curves.len() > 1 {
            format!("locus {}, w > 0", i + 1)
        } else {
            "L(j w), w > 0".into()
        };
        f.lines.push(Line {
            label: name,
            points: band.iter().map(|&(x, y)| (x, Some(y))).collect(),
            color: palette[i % palette.len()],
            dash: Dash::Solid,
            width: 2,
        });
        f.lines.push(Line {
            label: if curves.len() > 1 {
                format!("locus {}, w < 0", i + 1)
            } else {
                "w < 0".into()
            },
            points: band.iter().map(|&(x, y)| (x, Some(-y))).collect(),
            color: palette[i % palette.len()],
            dash: Dash::Dashed,
            width: 1,
        });
    }
    f.points.push(Points {
        label: "-1".into(),
        points: vec![(-1.0, 0.0)],
        color: colors::BARE,
        radius: 5,
    });
    render(&f).map_err(|e| format!("figure {title}: {e}"))
}
