//! `acld tune`: PD gains per patch under stability, margin and voltage limits, written
//! as the scenario with its `[control]` table.

use super::args::ModelArgs;
use acld_control::robust::{self, RobustRange};
use acld_control::spec::{ControlTable, SensorSpec};
use acld_control::tuning::{
    self, Assessment, Constraints, Cutoff, RefinedVerdict, TuneObjective, TuneOptions,
};
use acld_control::Sensor;
use clap::Args;
use std::path::{Path, PathBuf};

/// Arguments of `acld tune`.
#[derive(Args, Debug)]
pub struct TuneArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// The sensor: a position XI (0..1) of the host's transverse displacement w, shared
    /// by every patch; with one patch also `extension` (its own axial extension,
    /// collocated) or `slope` (the slope difference over it).
    #[arg(long, value_name = "XI|extension|slope", allow_negative_numbers = true)]
    sensor: String,
    /// What to optimize: `ke` (band-averaged kinetic energy, minimized), `sound-power`
    /// (band-averaged, minimized) or `damping` (the smallest closed-loop flexural loss
    /// factor in the band, maximized).
    #[arg(long, value_name = "ke|sound-power|damping")]
    objective: String,
    /// The band FROM-TO (Hz), e.g. 10-500.
    #[arg(long, value_name = "FROM-TO")]
    band: String,
    /// Band frequencies (evenly spaced, both ends included) for the averages and the
    /// voltage limit.
    #[arg(long, value_name = "N", default_value_t = 400)]
    points: usize,
    /// Least gain margin (dB).
    #[arg(
        long,
        value_name = "DB",
        default_value_t = 6.0,
        allow_negative_numbers = true
    )]
    gain_margin: f64,
    /// Least phase margin (deg).
    #[arg(
        long,
        value_name = "DEG",
        default_value_t = 30.0,
        allow_negative_numbers = true
    )]
    phase_margin: f64,
    /// Loop bandwidth: a first-order low-pass on the sensor signal at HZ; `none` for
    /// no low-pass; `auto` (the default): none if that design is stable on every pole
    /// of the refined models (the finite elements at 2 and 4 times the count), else
    /// the highest of 8, 4, 2, 1, 1/2, 1/4, 1/8 times the band's top that is. Fixed
    /// cutoffs are checked on the refined models too, and the JSON says so.
    #[arg(
        long,
        value_name = "HZ|auto|none",
        default_value = "auto",
        allow_negative_numbers = true
    )]
    cutoff: String,
    /// Nelder-Mead starts (run in parallel).
    #[arg(long, value_name = "N", default_value_t = 8)]
    starts: usize,
    /// Nelder-Mead iterations per start.
    #[arg(long, value_name = "N", default_value_t = 150)]
    iterations: u64,
    /// Robustness: the core's modulus scaled from 1 - X to 1 + X (e.g. 0.3).
    #[arg(long, value_name = "X", allow_negative_numbers = true)]
    robust_modulus: Option<f64>,
    /// Robustness: the host's Young's modulus scaled from 1 - X to 1 + X.
    #[arg(long, value_name = "X", allow_negative_numbers = true)]
    robust_stiffness: Option<f64>,
    /// Robustness: points per range (odd).
    #[arg(long, value_name = "N", default_value_t = 3)]
    robust_points: usize,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// The scenario with its `[control]` table (TOML), written whole or not at all.
    #[arg(long, value_name = "FILE.toml")]
    out: PathBuf,
}

/// `FROM-TO` in Hz (either may be in exponent form, `1e1-5e2`).
pub fn parse_band(text: &str) -> Result<(f64, f64), String> {
    let bad = || {
        format!("invalid input: `--band` = {text}; allowed: FROM-TO in Hz with 0 < FROM < TO, e.g. 10-500")
    };
    for (i, c) in text.char_indices() {
        if c == '-' && i > 0 {
            let (a, b) = (&text[..i], &text[i + 1..]);
            if let (Ok(a), Ok(b)) = (a.trim().parse::<f64>(), b.trim().parse::<f64>()) {
                if a.is_finite() && b.is_finite() && a > 0.0 && b > a {
                    for (flag, f) in [("--band FROM", a), ("--band TO", b)] {
                        acld::core::layout::check_frequency(flag, f).map_err(|e| e.to_string())?;
                    }
                    return Ok((a, b));
                }
                return Err(bad());
            }
        }
    }
    Err(bad())
}

/// The sensor shared by every patch.
pub fn parse_sensor(text: &str, n_patches: usize) -> Result<Sensor, String> {
    match text {
        "extension" | "slope" if n_patches == 1 => Ok(if text == "slope" {
            Sensor::SlopeDifference { patch: 0 }
        } else {
            Sensor::Extension { patch: 0 }
        }),
        "extension" | "slope" => Err(format!(
            "invalid input: `--sensor` = {text}; allowed: with {n_patches} patches one point sensor XI shared by all (a per-patch sensor gives several loops, whose margins are not computed)"
        )),
        _ => match text.parse::<f64>() {
            Ok(xi) if xi.is_finite() && (0.0..=1.0).contains(&xi) => Ok(Sensor::Point { xi }),
            _ => Err(format!(
                "invalid input: `--sensor` = {text}; allowed: a position xi from 0 to 1, `extension` or `slope`"
            )),
        },
    }
}

fn parse_objective(text: &str) -> Result<TuneObjective, String> {
    match text {
        "ke" => Ok(TuneObjective::KineticEnergy),
        "sound-power" => Ok(TuneObjective::SoundPower),
        "damping" => Ok(TuneObjective::Damping),
        _ => Err(format!(
            "invalid input: `--objective` = {text}; allowed: ke, sound-power or damping"
        )),
    }
}

/// The scenario with `control` as its `[control]` table (one already in the scenario
/// replaced; checked to read back as the same table), written atomically: a failed
/// run leaves `out` as it was.
pub fn write_with_control(
    scenario: &acld::core::Scenario,
    control: &ControlTable,
    out: &Path,
) -> Result<(), String> {
    let text = scenario.to_toml_string().map_err(|e| e.to_string())?;
    let full = control.with_scenario(&text).map_err(|e| e.to_string())?;
    acld::output::write_atomic(out, full.as_bytes())
        .map_err(|e| format!("cannot write `--out` {}: {e}", out.display()))
}

/// `--cutoff`: HZ, `auto` or `none`.
fn parse_cutoff(text: &str) -> Result<Cutoff, String> {
    match text {
        "auto" => Ok(Cutoff::Search),
        "none" => Ok(Cutoff::Fixed(None)),
        _ => {
            let f: f64 = text.parse().map_err(|_| {
                format!("invalid input: `--cutoff` = {text}; allowed: a frequency in Hz, `auto` or `none`")
            })?;
            acld::core::layout::check_frequency("--cutoff", f).map_err(|e| e.to_string())?;
            Ok(Cutoff::Fixed(Some(f)))
        }
    }
}

fn refined_json(v: &[RefinedVerdict]) -> serde_json::Value {
    serde_json::json!(v
        .iter()
        .map(|r| serde_json::json!({
            "elements": r.elements,
            "order": r.order,
            "resolves_to_hz": r.resolves_to_hz,
            "stable": r.stable,
            "max_real_part": r.max_real_part,
            "unstable_poles": r.unstable_poles,
            "lowest_unstable_hz": r.lowest_unstable_hz,
            "stable_at_gain_margin": r.stable_at_gain_margin,
        }))
        .collect::<Vec<_>>())
}

fn margin_text(v: Option<f64>, unit: &str) -> String {
    v.map_or("none (never crosses)".into(), |x| format!("{x:.2} {unit}"))
}

fn summary_json(a: &Assessment, o: TuneObjective) -> serde_json::Value {
    let bs = a.band_stability.as_ref();
    serde_json::json!({
        "objective": a.objective,
        "objective_unit": o.unit(),
        "kp": a.gains.kp,
        "kd": a.gains.kd,
        // Every pole of the realization, the unresolved ones too: never claims more
        // than the model shows. The design's own verdict is the resolved band's.
        "stable": bs.map_or(a.unstable == 0, |b| b.all.stable),
        "stable_in_resolved_band": a.unstable == 0,
        "unresolved_unstable_poles": bs.map(|b| b.unresolved_unstable),
        "lowest_unresolved_unstable_hz": bs.and_then(|b| b.lowest_unresolved_unstable_hz),
        "margins_to_hz": a.band_to_hz,
        "unresolved_crossings": a.unresolved,
        "max_real_part": a.max_real_part,
        "gain_margin_db": a.gain_margin_db,
        "phase_margin_deg": a.phase_margin_deg,
        "peak_voltage_v": a.band.peak_voltage,
        "peak_voltage_freq_hz": a.band.peak_voltage_freq_hz,
        "kinetic_energy_db": a.band.kinetic_energy_db(),
        "sound_power_db": a.band.sound_power_db(),
        "min_loss_factor": a.min_loss_factor,
        "feasible": a.feasible(),
    })
}

/// Runs `acld tune`.
pub fn run(args: &TuneArgs) -> Result<(), String> {
    let layout = super::commands::state_space_layout(&args.model, "tune")?;
    let np = layout.patches().len();
    if np == 0 {
        return Err("the scenario has no [[patch]]: feedback needs at least one".into());
    }
    let sensor = parse_sensor(&args.sensor, np)?;
    let objective = parse_objective(&args.objective)?;
    if objective != TuneObjective::Damping {
        // The response to a load that excites nothing is numerical noise.
        acld::evaluate::check_load(&layout).map_err(|e| format!("{e}; nothing written"))?;
    }
    let band = parse_band(&args.band)?;
    let cutoff = parse_cutoff(&args.cutoff)?;
    // Fail on the output path before the work, not after.
    acld::output::destination(&args.out)
        .map_err(|e| format!("cannot write `--out` {}: {e}", args.out.display()))?;
    let constraints = Constraints {
        gain_margin_db: args.gain_margin,
        phase_margin_deg: args.phase_margin,
        max_voltage: layout.max_voltages(),
    };
    let err = |e: acld_control::ControlError| e.to_string();
    let started = std::time::Instant::now();
    let rolled = tuning::tune_rolled_off(
        &layout,
        sensor,
        cutoff,
        objective,
        constraints.clone(),
        band,
        args.points,
        &TuneOptions {
            starts: args.starts,
            iterations: args.iterations,
            ..TuneOptions::default()
        },
    )
    .map_err(err)?;
    let result = &rolled.result;
    let cutoff_hz = rolled.cutoff_hz;
    if !rolled.holds {
        eprintln!(
            "warning: the design is not stable on every pole of the refined models ({}); it is certified only below {:.1} Hz: try a lower --cutoff",
            rolled
                .refined
                .iter()
                .map(|r| format!("{} elements", r.elements))
                .collect::<Vec<_>>()
                .join(", "),
            result.resolves_to_hz
        );
    }
    let elapsed = started.elapsed().as_secs_f64();
    let robust = if args.robust_modulus.is_some() || args.robust_stiffness.is_some() {
        Some(
            robust::sweep(
                &layout,
                sensor,
                cutoff_hz,
                objective,
                &constraints,
                band,
                args.points,
                &result.best.gains,
                RobustRange {
                    modulus: args.robust_modulus.unwrap_or(0.0),
                    host_stiffness: args.robust_stiffness.unwrap_or(0.0),
                    points: args.robust_points,
                },
            )
            .map_err(err)?,
        )
    } else {
        None
    };

    let best = &result.best;
    let control = ControlTable {
        sensor: Some(SensorSpec::of(&sensor)),
        cutoff_hz,
        kp: Some(best.gains.kp.clone()),
        kd: Some(best.gains.kd.clone()),
        rational: Vec::new(),
    };
    write_with_control(layout.scenario(), &control, &args.out)?;

    if args.json {
        let mut doc = serde_json::json!({
            "objective_name": objective.cli_name(),
            "band_hz": [band.0, band.1],
            "result": summary_json(best, objective),
            "passive": summary_json(&result.passive, objective),
            "resolves_to_hz": result.resolves_to_hz,
            "starts": result.starts.iter().map(|s| serde_json::json!({
                "start_kp": s.start.kp, "start_kd": s.start.kd,
                "evaluations": s.evaluations,
                "objective": s.result.as_ref().map(|a| a.objective),
                "kp": s.result.as_ref().map(|a| a.gains.kp.clone()),
                "kd": s.result.as_ref().map(|a| a.gains.kd.clone()),
            })).collect::<Vec<_>>(),
            "seconds": elapsed,
            // The low-pass and the design's verdict on every pole of the refined
            // models (the tuning model certifies only `resolves_to_hz`).
            "cutoff_hz": cutoff_hz,
            "cutoff_searched": rolled.searched,
            "proportional_only": rolled.proportional_only,
            "stable_on_refined_models": rolled.holds,
            "refined_models": refined_json(&rolled.refined),
            "cutoffs_tried": rolled.trials.iter().map(|t| serde_json::json!({
                "cutoff_hz": t.cutoff_hz,
                "proportional_only": t.proportional_only,
                "tuned": t.tuned,
                "objective": t.objective,
                "holds": t.holds,
                "refined_models": refined_json(&t.refined),
            })).collect::<Vec<_>>(),
        });
        if let Some(r) = &robust {
            doc["robustness"] = serde_json::json!({
                "nominal": summary_json(&r.nominal.assessment, objective),
                "worst": summary_json(&r.points[r.worst].assessment, objective),
                "worst_modulus_scale": r.points[r.worst].modulus_scale,
                "worst_host_stiffness_scale": r.points[r.worst].host_stiffness_scale,
                "points": r.points.iter().map(|p| serde_json::json!({
                    "modulus_scale": p.modulus_scale,
                    "host_stiffness_scale": p.host_stiffness_scale,
                    "stable": p.stable(),
                    "objective": p.assessment.objective,
                    "gain_margin_db": p.assessment.gain_margin_db,
                    "phase_margin_deg": p.assessment.phase_margin_deg,
                })).collect::<Vec<_>>(),
            });
        }
        println!(
            "{}",
            serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())?
        );
    } else {
        println!(
            "tuned PD feedback V_k = -(KP_k y + KD_k dy/dt), y = {}{}; {} starts in {elapsed:.2} s",
            sensor.describe(),
            cutoff_hz.map_or(String::new(), |c| format!(
                ", low-pass at {c} Hz{}",
                if rolled.searched { " (searched)" } else { "" }
            )),
            result.starts.len()
        );
        if rolled.proportional_only {
            println!(
                "  proportional only (KD = 0, no low-pass): no low-pass tried made the PD stable on every pole of the refined models"
            );
        }
        for k in 0..np {
            println!(
                "  patch {}: KP = {:.6e}, KD = {:.6e}",
                k + 1,
                best.gains.kp[k],
                best.gains.kd[k]
            );
        }
        if best
            .gains
            .kp
            .iter()
            .chain(&best.gains.kd)
            .all(|&g| g == 0.0)
        {
            println!(
                "note: no nonzero gains met the constraints better than the passive treatment (zero gain); a sensor at a node of every mode (w = 0 there) sees nothing"
            );
        }
        println!(
            "{} over {}-{} Hz: {:.4} {} (passive {:.4} {})",
            objective.describe(),
            band.0,
            band.1,
            best.objective,
            objective.unit(),
            result.passive.objective,
            objective.unit()
        );
        println!(
            "stable below {:.1} Hz (the band the model resolves): {} (largest real part there {:.4e} rad/s)",
            result.resolves_to_hz,
            best.unstable == 0,
            best.max_real_part.unwrap_or(f64::NAN),
        );
        if let Some(b) = best
            .band_stability
            .as_ref()
            .filter(|b| b.unresolved_unstable > 0)
        {
            println!(
                "  above it: {} poles in the right half-plane (the lowest at {:.0} Hz, largest real part {:.3e} rad/s): the discretization's modes, not resolved, so not trusted either way; {}",
                b.unresolved_unstable,
                b.lowest_unresolved_unstable_hz.unwrap_or(f64::NAN),
                b.unresolved_max_real_part.unwrap_or(f64::NAN),
                if rolled.holds {
                    "the refined models below decide"
                } else {
                    "a built loop needs roll-off (--cutoff) or damping there"
                }
            );
        }
        let refined_text: Vec<String> = rolled
            .refined
            .iter()
            .map(|r| {
                format!(
                    "{} elements: {}",
                    r.elements,
                    if r.holds() {
                        "stable".to_string()
                    } else if r.stable {
                        "stable, but not at the gain margin's ends".to_string()
                    } else {
                        format!(
                            "{} poles unstable, the lowest at {:.0} Hz",
                            r.unstable_poles,
                            r.lowest_unstable_hz.unwrap_or(f64::NAN)
                        )
                    }
                )
            })
            .collect();
        println!(
            "every pole of the refined models (the gains and the gains times 10^(+-{} dB/20)): {}; {}",
            args.gain_margin,
            refined_text.join(", "),
            if rolled.holds {
                "the design holds"
            } else {
                "the design does NOT hold above the band: try a lower --cutoff"
            }
        );
        println!(
            "gain margin: {} (needed {} dB); phase margin: {} (needed {} deg); over 0-{:.1} Hz",
            margin_text(best.gain_margin_db, "dB"),
            args.gain_margin,
            acld_control::phase_margin_text(best.phase_margin_deg),
            args.phase_margin,
            best.band_to_hz
        );
        if best.unresolved.crossings > 0 {
            println!(
                "  above it: {} loop crossings from {:.0} Hz (gain margin {}, phase margin {}), not resolved, not constraints",
                best.unresolved.crossings,
                best.unresolved.lowest_hz.unwrap_or(f64::NAN),
                margin_text(best.unresolved.gain_margin_db, "dB"),
                acld_control::phase_margin_text(best.unresolved.phase_margin_deg)
            );
        }
        for (k, (v, f)) in best
            .band
            .peak_voltage
            .iter()
            .zip(&best.band.peak_voltage_freq_hz)
            .enumerate()
        {
            let lim = constraints
                .max_voltage
                .as_ref()
                .map_or(String::new(), |l| format!(" (limit {} V)", l[k]));
            println!("peak voltage, patch {}: {v:.4} V at {f} Hz{lim}", k + 1);
        }
        if let Some(r) = &robust {
            let w = &r.points[r.worst];
            let row = |name: &str, a: &Assessment| {
                println!(
                    "  {name:<28} {:>8} {:>12.4} {:>14} {:>14} {:>12.4}",
                    if a.unstable == 0 { "yes" } else { "NO" },
                    a.objective,
                    margin_text(a.gain_margin_db, "dB"),
                    acld_control::phase_margin_text(a.phase_margin_deg),
                    a.band.peak_voltage.iter().cloned().fold(0.0, f64::max)
                )
            };
            println!(
                "robustness over {} points (modulus x {:.3}..{:.3}, host stiffness x {:.3}..{:.3}):",
                r.points.len(),
                r.points.first().map_or(1.0, |p| p.modulus_scale),
                r.points.last().map_or(1.0, |p| p.modulus_scale),
                r.points
                    .iter()
                    .map(|p| p.host_stiffness_scale)
                    .fold(f64::INFINITY, f64::min),
                r.points
                    .iter()
                    .map(|p| p.host_stiffness_scale)
                    .fold(0.0, f64::max)
            );
            println!(
                "  {:<28} {:>8} {:>12} {:>14} {:>14} {:>12}",
                "", "stable", "objective", "gain margin", "phase margin", "peak V"
            );
            row("nominal", &r.nominal.assessment);
            row(
                &format!(
                    "worst (G x {:.3}, E_b x {:.3})",
                    w.modulus_scale, w.host_stiffness_scale
                ),
                &w.assessment,
            );
        }
        eprintln!("wrote {}", args.out.display());
    }
    Ok(())
}
