//! `acld fit-controller`: the sensor-to-voltage transfer function an open-loop
//! strategy implies for the reference load, `H*(w) = -V*(w) / y(w)` (so that
//! `V = -H y`, the `[control]` convention), fitted by a stable proper rational `H(s)`
//! and written as `[[control.rational]]`; the fitted controller's closed loop against
//! the ideal it came from.

use super::args::ModelArgs;
use super::tune::{parse_band, parse_sensor, write_with_control};
use acld::core::Model;
use acld::ideal_control::{fit_controller, ideal_points, FittedController, Ideal};
use acld_control::fit::{closed_loop_eigenvalues, FitMethod, ZerosPolesGain};
use acld_control::spec::{ControlTable, RationalSpec, SensorSpec};
use acld_control::tuning::{BandResponse, LoopPlant};
use acld_control::{ClosedLoop, Feedback, HostDamping};
use clap::Args;
use num_complex::Complex64 as c64;
use std::f64::consts::PI;
use std::path::PathBuf;

/// Arguments of `acld fit-controller`.
#[derive(Args, Debug)]
pub struct FitControllerArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// The open-loop strategy whose voltage is to be reproduced: `max` (loss factor),
    /// `min-ke` or `min-power`.
    #[arg(long, value_name = "max|min-ke|min-power")]
    strategy: String,
    /// The sensor: a position XI (0..1) of the host's transverse displacement w, shared
    /// by every patch; with one patch also `extension` or `slope`.
    #[arg(long, value_name = "XI|extension|slope", allow_negative_numbers = true)]
    sensor: String,
    /// Order of H(s) (poles, conjugates counted), 1 to 40.
    #[arg(long, value_name = "N")]
    order: usize,
    /// The band FROM-TO (Hz) of the fit and of the comparison.
    #[arg(long, value_name = "FROM-TO")]
    band: String,
    /// Band frequencies (evenly spaced, both ends included).
    #[arg(long, value_name = "N", default_value_t = 400)]
    points: usize,
    /// `vector-fitting`, `fixed-poles` (convex: the starting poles kept, residues by
    /// least squares) or `best` (both, the smaller rms error kept).
    #[arg(long, value_name = "NAME", default_value = "best")]
    method: String,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// The scenario with its `[control]` table (TOML), written whole or not at all.
    #[arg(long, value_name = "FILE.toml")]
    out: PathBuf,
}

fn db_mean(values_db: &[f64], db: fn(f64) -> f64) -> f64 {
    let mean = values_db
        .iter()
        .map(|x| 1e-12 * 10f64.powf(x / 10.0))
        .sum::<f64>()
        / values_db.len().max(1) as f64;
    db(mean)
}

/// Runs `acld fit-controller`.
pub fn run(args: &FitControllerArgs) -> Result<(), String> {
    let layout = super::commands::state_space_layout(&args.model, "fit-controller")?;
    let np = layout.patches().len();
    if np == 0 {
        return Err("the scenario has no [[patch]]: feedback needs at least one".into());
    }
    let sensor = parse_sensor(&args.sensor, np)?;
    let band = parse_band(&args.band)?;
    let ideal_kind = Ideal::from_cli(&args.strategy).ok_or_else(|| {
        format!(
            "invalid input: `--strategy` = {}; allowed: max, min-ke or min-power",
            args.strategy
        )
    })?;
    let methods: Vec<FitMethod> = match args.method.as_str() {
        "vector-fitting" => vec![FitMethod::VectorFitting],
        "fixed-poles" => vec![FitMethod::FixedPoles],
        "best" => vec![FitMethod::VectorFitting, FitMethod::FixedPoles],
        other => {
            return Err(format!(
                "invalid input: `--method` = {other}; allowed: vector-fitting, fixed-poles or best"
            ))
        }
    };
    if !(2..=100_000).contains(&args.points) {
        return Err(format!(
            "invalid input: `--points` = {}; allowed: 2 to 100000",
            args.points
        ));
    }
    acld::output::destination(&args.out)
        .map_err(|e| format!("cannot write `--out` {}: {e}", args.out.display()))?;
    let started = std::time::Instant::now();

    // The ideal: the strategy's voltages and the sensor's reading under them.
    let model = Model::new(&layout).map_err(|e| e.to_string())?;
    let row = sensor.row(&model).map_err(|e| e.to_string())?;
    let freqs: Vec<f64> = (0..args.points)
        .map(|i| band.0 + (band.1 - band.0) * i as f64 / (args.points - 1) as f64)
        .collect();
    let ideal = ideal_points(&layout, sensor, &[ideal_kind], &freqs)?.remove(0);

    // One fit per patch.
    let fits: Vec<FittedController> = (0..np)
        .map(|k| fit_controller(&ideal, k, args.order, &methods, None))
        .collect::<Result<_, _>>()?;
    let zpk: Vec<ZerosPolesGain> = fits.iter().map(|f| f.zpk.clone()).collect();

    // The fitted controller's closed loop, with the scenario's own modulus.
    let ctl = |k: usize, s: c64| zpk[k].at(s);
    let resp = BandResponse::new(&model, &vec![row.clone(); np], &freqs, true)
        .map_err(|e| e.to_string())?;
    let closed = resp.evaluate(&ctl).map_err(|e| e.to_string())?;
    let passive = resp
        .evaluate(&|_, _| c64::new(0.0, 0.0))
        .map_err(|e| e.to_string())?;
    // A check of the chain: H* itself as the controller gives back the ideal (V* is
    // the fixed point of V = -H* y), by the band's forms instead of the strategy's solve.
    let step = (band.1 - band.0) / (args.points - 1) as f64;
    let ideal_h = |k: usize, s: c64| {
        let i = ((s.im / (2.0 * PI) - band.0) / step).round() as usize;
        ideal[i.min(ideal.len() - 1)].transfer(k)
    };
    let ideal_closed = resp.evaluate(&ideal_h).map_err(|e| e.to_string())?;
    // Stability: Nyquist on the realized model's plant, dense at the controller's poles.
    let mut dense = Vec::new();
    for z in &zpk {
        for p in z.poles.iter().filter(|p| p.im > 0.0) {
            let sigma = (-p.re).max(1e-12 * p.im);
            for t in -20..=20 {
                dense.push(p.im + sigma * t as f64 * 0.5);
            }
        }
    }
    let plant = LoopPlant::new(&layout, sensor, &dense).map_err(|e| e.to_string())?;
    let margins = plant.margins(&ctl);
    // The verdict of the poles: plant and controller states together.
    let zero = ClosedLoop::new(
        &layout,
        Feedback::common(np, sensor, 0.0, 0.0),
        HostDamping::Reject,
    )
    .map_err(|e| e.to_string())?;
    let models: Vec<_> = fits.iter().map(|f| f.fit.model.clone()).collect();
    let verdict = acld_control::Stability::of(
        closed_loop_eigenvalues(&zero, &models).map_err(|e| e.to_string())?,
    );
    let (max_re, stable) = (verdict.max_real_part, verdict.stable);
    let ideal_ke = db_mean(
        &ideal
            .iter()
            .map(|x| x.kinetic_energy_db)
            .collect::<Vec<_>>(),
        acld::core::acoustics::energy_db,
    );
    let ideal_power: Option<f64> = ideal
        .iter()
        .map(|x| x.sound_power_db)
        .collect::<Option<Vec<f64>>>()
        .map(|v| db_mean(&v, acld::core::acoustics::power_db));
    let ideal_peak: Vec<f64> = (0..np)
        .map(|k| {
            ideal
                .iter()
                .map(|x| x.voltages[k].norm())
                .fold(0.0, f64::max)
        })
        .collect();

    let control = ControlTable {
        sensor: Some(SensorSpec::of(&sensor)),
        rational: zpk
            .iter()
            .map(|z| RationalSpec::of(z.gain, &z.zeros, &z.poles))
            .collect(),
        ..ControlTable::default()
    };
    write_with_control(layout.scenario(), &control, &args.out)?;
    let elapsed = started.elapsed().as_secs_f64();

    if args.json {
        let doc = serde_json::json!({
            "strategy": args.strategy,
            "order": args.order,
            "band_hz": [band.0, band.1],
            "fits": fits.iter().map(|FittedController { fit: best, all, .. }| serde_json::json!({
                "method": best.method.cli_name(),
                "rms_relative_error": best.rms_relative_error,
                "max_relative_error": best.max_relative_error,
                "methods": all.iter().map(|f| serde_json::json!({
                    "method": f.method.cli_name(),
                    "rms_relative_error": f.rms_relative_error,
                    "max_relative_error": f.max_relative_error,
                    "iterations": f.iterations,
                })).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
            "controllers": zpk,
            "stable": stable,
            "max_real_part": max_re,
            "nyquist_unstable": margins.unstable,
            "gain_margin_db": margins.gain_margin_db,
            "phase_margin_deg": margins.phase_margin_deg,
            "fitted": {
                "kinetic_energy_db": closed.kinetic_energy_db(),
                "sound_power_db": closed.sound_power_db(),
                "peak_voltage_v": closed.peak_voltage,
            },
            "ideal": {
                "kinetic_energy_db": ideal_ke,
                "sound_power_db": ideal_power,
                "peak_voltage_v": ideal_peak,
            },
            "ideal_as_feedback": {
                "kinetic_energy_db": ideal_closed.kinetic_energy_db(),
                "sound_power_db": ideal_closed.sound_power_db(),
            },
            "passive": {
                "kinetic_energy_db": passive.kinetic_energy_db(),
                "sound_power_db": passive.sound_power_db(),
            },
            "seconds": elapsed,
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())?
        );
    } else {
        println!(
            "H*(w) = -V*(w)/y(w) of the `{}` strategy, y = {}, fitted over {}-{} Hz ({} points) at order {} in {elapsed:.2} s",
            args.strategy,
            sensor.describe(),
            band.0,
            band.1,
            args.points,
            args.order
        );
        for (k, FittedController { fit: best, all, .. }) in fits.iter().enumerate() {
            for f in all {
                println!(
                    "  patch {}: {:<15} rms relative error {:.3e}, max {:.3e}{}",
                    k + 1,
                    f.method.cli_name(),
                    f.rms_relative_error,
                    f.max_relative_error,
                    if f.method == best.method && all.len() > 1 {
                        "  (kept)"
                    } else {
                        ""
                    }
                );
            }
        }
        println!(
            "closed loop with the fitted controller: stable {stable} (largest real part {max_re:.4e} rad/s; {} right-half-plane poles by Nyquist); gain margin {}; phase margin {}",
            margins.unstable,
            margins
                .gain_margin_db
                .map_or("none (never crosses)".into(), |g| format!("{g:.2} dB")),
            acld_control::phase_margin_text(margins.phase_margin_deg)
        );
        if !stable {
            println!("  the closed loop is unstable: its frequency response below is not a steady state that can be reached");
        }
        println!(
            "{:<28} {:>18} {:>18} {:>14}",
            "band averages", "KE (dB re 1e-12 J)", "power (dB re 1e-12 W)", "peak |V| (V)"
        );
        let fmt = |x: Option<f64>| x.map_or("-".into(), |v| format!("{v:.3}"));
        let peak = |v: &[f64]| v.iter().cloned().fold(0.0, f64::max);
        println!(
            "{:<28} {:>18.3} {:>18} {:>14.3}",
            format!("ideal ({}, open loop)", args.strategy),
            ideal_ke,
            fmt(ideal_power),
            peak(&ideal_peak)
        );
        println!(
            "{:<28} {:>18.3} {:>18} {:>14.3}",
            "fitted controller (closed)",
            closed.kinetic_energy_db(),
            fmt(closed.sound_power_db()),
            peak(&closed.peak_voltage)
        );
        println!(
            "{:<28} {:>18.3} {:>18} {:>14.3}",
            "H* as feedback (check)",
            ideal_closed.kinetic_energy_db(),
            fmt(ideal_closed.sound_power_db()),
            peak(&ideal_closed.peak_voltage)
        );
        println!(
            "{:<28} {:>18.3} {:>18} {:>14}",
            "passive",
            passive.kinetic_energy_db(),
            fmt(passive.sound_power_db()),
            "0"
        );
        eprintln!("wrote {}", args.out.display());
    }
    Ok(())
}
