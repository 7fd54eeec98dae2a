//! What each command does; every number comes from the library.

use super::args::{ModelArgs, RangeArgs, StrategyArgs};
use acld::core::{scenarios, Layout, Model, Scenario};
use acld::evaluate::{Evaluator, EvaluatorOptions, Outcome, PointResult, StrategyResult};
use acld::sweep::{self, Grid};
use std::fmt::Write as _;
use std::path::Path;

/// Reads SCENARIO: an embedded name, or a path to a TOML file.
pub fn load_scenario(name: &str) -> Result<Scenario, String> {
    let path = std::path::Path::new(name);
    if path.is_file() {
        Scenario::from_toml_file(path).map_err(|e| format!("{name}: {e}"))
    } else if name.ends_with(".toml") || name.contains('/') {
        Err(format!("no such scenario file: {name}"))
    } else {
        scenarios::builtin(name).map_err(|e| e.to_string())
    }
}

/// Applies the overrides and validates.
pub fn layout(args: &ModelArgs) -> Result<Layout, String> {
    let mut s = scenario_with_overrides(args)?;
    if let Some(t) = &args.temperature {
        if t.contains(':') {
            return Err(format!(
                "invalid input: `--temperature` = {t}; allowed: one temperature in C (FROM:TO:STEP only with `acld sweep`)"
            ));
        }
        s = s.with_temperature(acld::temperature_map::parse_temperatures(t)?[0]);
        warn_if_no_shift(&s);
    }
    Layout::new(s).map_err(|e| e.to_string())
}

/// A temperature does nothing to a modulus without a shift law: say so.
fn warn_if_no_shift(s: &Scenario) {
    if !s
        .patches
        .iter()
        .any(|p| p.viscoelastic.modulus.shift().is_some())
    {
        eprintln!("note: no patch's modulus has a `wlf` or `arrhenius` shift: --temperature changes nothing");
    }
}

/// The scenario with every override but the temperature, not validated.
fn scenario_with_overrides(args: &ModelArgs) -> Result<Scenario, String> {
    let mut s = load_scenario(&args.scenario)?;
    if let Some(n) = args.modes_flexural {
        s.modes.flexural = n;
    }
    if let Some(n) = args.modes_longitudinal {
        s.modes.longitudinal = n;
    }
    if let Some(list) = &args.patches {
        s = s
            .with_patch_extents(&parse_extents(list)?)
            .map_err(|e| e.to_string())?;
    }
    if let Some(v) = args.max_voltage {
        // Range checked by `Layout::new`, which names the field; say which flag set it.
        if !(v.is_finite() && v >= 0.0) {
            return Err(format!(
                "invalid input: `--max-voltage` = {v}; allowed: a finite voltage >= 0 V (0 holds the patches at V = 0)"
            ));
        }
        s = s.with_max_voltage(Some(v));
    }
    Ok(s)
}

/// "0.05-0.25,0.55-0.75" -> [(0.05, 0.25), (0.55, 0.75)].
pub fn parse_extents(list: &str) -> Result<Vec<(f64, f64)>, String> {
    let bad = |item: &str| {
        format!("invalid input: `--patches` item `{item}`; allowed: START-END in xi (0 <= START < END <= 1), comma separated, e.g. 0.05-0.25,0.55-0.75")
    };
    list.split(',')
        .map(|item| {
            let item = item.trim();
            let (a, b) = item.split_once('-').ok_or_else(|| bad(item))?;
            let a: f64 = a.trim().parse().map_err(|_| bad(item))?;
            let b: f64 = b.trim().parse().map_err(|_| bad(item))?;
            Ok((a, b))
        })
        .collect()
}

pub fn scenarios() -> Result<(), String> {
    for name in scenarios::names() {
        let s = scenarios::builtin(name).map_err(|e| e.to_string())?;
        println!("{name:<18} {}", s.description);
    }
    Ok(())
}

pub fn scenario_show(name: &str) -> Result<(), String> {
    match scenarios::toml_text(name) {
        Ok(text) => print!("{text}"),
        Err(_) => {
            let s = load_scenario(name)?;
            print!("{}", s.to_toml_string().map_err(|e| e.to_string())?);
        }
    }
    Ok(())
}

pub fn modes(args: &ModelArgs, count: usize, damped: bool, json: bool) -> Result<(), String> {
    if count == 0 || count > acld::core::layout::MAX_MODES {
        return Err(format!(
            "invalid input: `--count` = {count}; allowed: an integer from 1 to {}",
            acld::core::layout::MAX_MODES
        ));
    }
    let layout = layout(args)?;
    if count > layout.scenario().modes.flexural {
        return Err(format!(
            "invalid input: `--count` = {count}; allowed: at most the flexural mode count N5 = {} (raise --modes-flexural)",
            layout.scenario().modes.flexural
        ));
    }
    let model = Model::new(&layout).map_err(|e| e.to_string())?;
    let modes = model
        .natural_frequencies(count)
        .map_err(|e| e.to_string())?;
    let f: Vec<f64> = modes.iter().map(|m| m.freq_hz).collect();
    let damped = if damped {
        Some(model.damped_modes(count).map_err(|e| e.to_string())?)
    } else {
        None
    };
    if json {
        let mut doc = serde_json::json!({ "natural_frequencies_hz": f });
        if let Some(d) = &damped {
            doc["damped_modes"] = d
                .iter()
                .map(|m| {
                    serde_json::json!({
                        "freq_hz": m.freq_hz,
                        "loss_factor": m.loss_factor,
                        "mse_loss_factor": m.mse_loss_factor,
                    })
                })
                .collect();
        }
        println!("{doc}");
    } else if let Some(d) = &damped {
        println!(
            "{:>4}  {:>12}  {:>14}  {:>12}  {:>12}",
            "mode", "f (Hz)", "damped f (Hz)", "loss factor", "MSE estimate"
        );
        for (i, (m, dm)) in modes.iter().zip(d).enumerate() {
            println!(
                "{:>4}  {:>12.4}  {:>14.4}  {:>12.5}  {:>12.5}",
                i + 1,
                m.freq_hz,
                dm.freq_hz,
                dm.loss_factor,
                dm.mse_loss_factor
            );
        }
    } else {
        println!("{:>4}  {:>12}", "mode", "f (Hz)");
        for (i, m) in modes.iter().enumerate() {
            println!("{:>4}  {:>12.4}", i + 1, m.freq_hz);
        }
    }
    Ok(())
}

pub fn eval(
    args: &ModelArgs,
    freq_hz: f64,
    solver: Option<String>,
    sound_power: bool,
    strategies: &StrategyArgs,
    json: bool,
) -> Result<(), String> {
    acld::core::layout::check_frequency("--freq", freq_hz).map_err(|e| e.to_string())?;
    let layout = layout(args)?;
    let ev = evaluator(&layout, solver, sound_power, strategies)?;
    let point = ev.evaluate(freq_hz).map_err(|e| e.to_string())?;
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&point).map_err(|e| e.to_string())?
        );
    } else {
        print!("{}", table(&point));
    }
    Ok(())
}

fn table(p: &PointResult) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "f = {} Hz", p.freq_hz);
    let _ = writeln!(
        s,
        "{:<9} {:>28} {:>12} {:>10} {:>10} {:>12}",
        "strategy", "V (V): |V| @ phase deg", "loss factor", "KE (dB)", "SWL (dB)", "d2eta/dVdV*"
    );
    let mut row = |name: &str, r: &StrategyResult| {
        let v: Vec<String> = r
            .voltages
            .iter()
            .map(|v| format!("{:.4} @ {:.1}", v.abs, v.im.atan2(v.re).to_degrees()))
            .collect();
        let _ = writeln!(
            s,
            "{:<9} {:>28} {:>12.5} {:>10.2} {:>10} {:>12}",
            name,
            v.join(", "),
            r.loss_factor,
            r.kinetic_energy_db,
            r.sound_power_db
                .map(|x| format!("{x:.2}"))
                .unwrap_or_else(|| "-".into()),
            r.second_variation_re
                .map(|x| format!("{x:.3e}"))
                .unwrap_or_else(|| "-".into()),
        );
    };
    let mut failed = Vec::new();
    for (name, o) in p.strategies.all() {
        match o {
            Outcome::Ok(r) => row(name, &r),
            Outcome::Failed { error } => failed.push(format!("{name}: {error}")),
        }
    }
    let _ = writeln!(
        s,
        "{:<9} {:>28} {:>12} {:>10.2} {:>10}",
        "bare",
        "(no patch, eta_b = 1e-3)",
        "-",
        p.bare.kinetic_energy_db,
        p.bare
            .sound_power_db
            .map(|x| format!("{x:.2}"))
            .unwrap_or_else(|| "-".into())
    );
    if let Some(r) = p.max() {
        let _ = writeln!(
            s,
            "max by `{}`: {:?}, {} iterations{}",
            r.solver.unwrap_or("?"),
            r.status.unwrap(),
            r.iterations.unwrap_or(0),
            r.certificate_gap
                .map(|g| format!(", certificate gap {g:.2e}"))
                .unwrap_or_default()
        );
    }
    for f in failed {
        let _ = writeln!(s, "{f}");
    }
    s
}

/// The grid from the flags, each bound defaulting to the scenario's [sweep].
fn grid(layout: &Layout, range: &RangeArgs, points: Option<usize>, log: bool) -> Grid {
    let d = layout.scenario().sweep;
    let from_hz = range.from.unwrap_or(d.from_hz);
    let to_hz = range.to.unwrap_or(d.to_hz);
    match points {
        Some(points) => Grid::Points {
            from_hz,
            to_hz,
            points,
            log,
        },
        None => Grid::Step {
            from_hz,
            to_hz,
            step_hz: range.step.unwrap_or(d.step_hz),
        },
    }
}

fn write_file(path: &Path, text: &str) -> Result<(), String> {
    sweep::write_atomic(path, text.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

#[allow(clippy::too_many_arguments)]
pub fn sweep(
    args: &ModelArgs,
    range: &RangeArgs,
    points: Option<usize>,
    log: bool,
    solver: Option<String>,
    sound_power: bool,
    strategies: &StrategyArgs,
    out: &Path,
) -> Result<(), String> {
    if let Some(t) = args.temperature.as_deref().filter(|t| t.contains(':')) {
        return temperature_sweep(
            args,
            t,
            range,
            points,
            log,
            solver,
            sound_power,
            strategies,
            out,
        );
    }
    let layout = layout(args)?;
    let freqs = grid(&layout, range, points, log).frequencies()?;
    let ev = evaluator(&layout, solver, sound_power, strategies)?;
    let start = std::time::Instant::now();
    let pb = acld::report::progress_bar(freqs.len() as u64, true);
    let rows = sweep::run_observed(&ev, &freqs, &|| pb.inc(1));
    pb.finish_and_clear();
    write_file(out, &sweep::csv(&rows, ev.model().n_patches(), sound_power))?;
    eprintln!(
        "wrote {} ({} frequencies, {} to {} Hz, max by `{}`, {:.2} s)",
        out.display(),
        rows.len(),
        freqs[0],
        freqs[freqs.len() - 1],
        ev.solver_name(),
        start.elapsed().as_secs_f64()
    );
    if let Some(f) = sweep::failure_summary(&rows) {
        eprintln!("note: {f} (empty cells; see the status columns)");
    }
    Ok(())
}

/// `acld sweep --temperature FROM:TO:STEP`: the long-format map CSV, the carpet SVG
/// beside it, and the per-temperature summary on stdout.
#[allow(clippy::too_many_arguments)]
fn temperature_sweep(
    args: &ModelArgs,
    temperatures: &str,
    range: &RangeArgs,
    points: Option<usize>,
    log: bool,
    solver: Option<String>,
    sound_power: bool,
    strategies: &StrategyArgs,
    out: &Path,
) -> Result<(), String> {
    use acld::temperature_map as tm;
    let temps = tm::parse_temperatures(temperatures)?;
    let s = scenario_with_overrides(args)?;
    warn_if_no_shift(&s);
    // Validated at the first temperature: the grid and the flags' errors come first.
    let first = Layout::new(s.clone().with_temperature(temps[0]))
        .map_err(|e| format!("at --temperature {}: {e}", temps[0]))?;
    let freqs = grid(&first, range, points, log).frequencies()?;
    let extras = acld::strategies::parse_list(&strategies.strategies, strategies.at)?;
    let opts = EvaluatorOptions {
        solver,
        sound_power,
    };
    let start = std::time::Instant::now();
    let pb = acld::report::progress_bar((freqs.len() * temps.len()) as u64, true);
    let map = tm::run(&s, &temps, &freqs, &opts, &extras, &|| pb.inc(1))?;
    pb.finish_and_clear();
    let svg = out.with_extension("svg");
    let fig = tm::carpet(
        &format!(
            "{}: loss factor over frequency, {} to {} C",
            s.name,
            temps[0],
            temps[temps.len() - 1]
        ),
        &map,
    );
    let svg_text = acld::plots::render(&fig)?;
    write_file(out, &tm::csv(&map, s.patches.len(), sound_power))?;
    write_file(&svg, &svg_text)?;
    let sum = tm::summary(&map);
    println!(
        "{:>8}  {:>13}  {:>13}  {:>13}  {:>13}",
        "T (C)", "passive mean", "max mean", "passive peak", "max peak"
    );
    for t in &sum {
        println!(
            "{:>8}  {:>13.5}  {:>13.5}  {:>13.5}  {:>13.5}",
            t.temperature_c, t.passive_mean, t.max_mean, t.passive_peak, t.max_peak
        );
    }
    if let Some((lo, hi)) = tm::working_band(&sum, 0.5) {
        println!(
            "band where the band-mean maximum loss factor is at least half its best: {lo} to {hi} C"
        );
    }
    eprintln!(
        "wrote {} and {} ({} temperatures x {} frequencies, {} to {} Hz, {:.2} s)",
        out.display(),
        svg.display(),
        temps.len(),
        freqs.len(),
        freqs[0],
        freqs[freqs.len() - 1],
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

pub fn frf(args: &ModelArgs, at: f64, range: &RangeArgs, out: &Path) -> Result<(), String> {
    let layout = layout(args)?;
    let freqs = grid(&layout, range, None, false).frequencies()?;
    let model = Model::new(&layout).map_err(|e| e.to_string())?;
    let rows = sweep::frf(&model, at, &freqs)?;
    write_file(out, &sweep::frf_csv(&rows, at))?;
    eprintln!(
        "wrote {} ({} frequencies, displacement at xi = {at} per volt and per pascal)",
        out.display(),
        rows.len()
    );
    Ok(())
}

pub fn reproduce(out: &Path, step: f64, strategies: bool) -> Result<(), String> {
    let start = std::time::Instant::now();
    let opts = acld::report::ReproduceOptions {
        out_dir: out.to_path_buf(),
        step_hz: step,
        progress: true,
        strategies,
        ..Default::default()
    };
    let done = acld::report::reproduce(&opts)?;
    println!(
        "wrote {} files into {} in {:.2} s:",
        done.files.len(),
        out.display(),
        start.elapsed().as_secs_f64()
    );
    for f in &done.files {
        println!("  {}", f.display());
    }
    println!("read {} first", out.join("report.md").display());
    Ok(())
}

/// The evaluator of `eval` and `sweep`: the backend and the extra strategies asked for.
fn evaluator(
    layout: &Layout,
    solver: Option<String>,
    sound_power: bool,
    strategies: &StrategyArgs,
) -> Result<Evaluator, String> {
    let extras = acld::strategies::parse_list(&strategies.strategies, strategies.at)?;
    Evaluator::new(
        layout,
        EvaluatorOptions {
            solver,
            sound_power,
        },
    )?
    .with_strategies(&extras)
}
