//! What each command does; every number comes from the library.

use super::args::{Format, ModelArgs, OutputArgs, RangeArgs, StrategyArgs};
use acld::core::{scenarios, Layout, Model, Scenario};
use acld::evaluate::{Evaluator, EvaluatorOptions, Outcome, PointResult, StrategyResult};
use acld::sweep::{self, fmt_num, Grid, GridPlan};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

static QUIET: AtomicBool = AtomicBool::new(false);

/// `--quiet`: no progress bars and no notes on stderr.
pub fn set_quiet(quiet: bool) {
    QUIET.store(quiet, Ordering::Relaxed);
}

pub(super) fn quiet() -> bool {
    QUIET.load(Ordering::Relaxed)
}

/// A note on stderr (left out with `--quiet`).
pub(super) fn note(msg: &str) {
    if !quiet() {
        eprintln!("{msg}");
    }
}

/// Largest scenario file read (bytes): a TOML scenario is a few kB.
const MAX_SCENARIO_BYTES: u64 = 1 << 20;

/// Reads SCENARIO. The rule: an embedded name (see `acld scenarios`) is the embedded
/// scenario, even when a file of that name exists (`./NAME` reads the file); anything
/// else is a path to a TOML file. Says on stderr which one was loaded.
pub fn load_scenario(name: &str) -> Result<Scenario, String> {
    let embedded = scenarios::names().any(|n| n == name);
    if embedded {
        let s = scenarios::builtin(name).map_err(|e| e.to_string())?;
        let shadow = if Path::new(name).exists() {
            format!("; the file ./{name} is not read: give ./{name} for it")
        } else {
            String::new()
        };
        note(&format!("scenario: embedded `{name}`{shadow}"));
        return Ok(s);
    }
    let path = Path::new(name);
    let what = |kind: &str| format!("scenario `{name}` is {kind}, not a TOML file");
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(if name.ends_with(".toml") || name.contains('/') {
                if std::fs::symlink_metadata(path).is_ok() {
                    format!("no such scenario file: {name} (a symbolic link to a missing file)")
                } else {
                    format!("no such scenario file: {name}")
                }
            } else {
                scenarios::builtin(name)
                    .err()
                    .map(|e| e.to_string())
                    .unwrap_or_else(|| format!("no such scenario file: {name}"))
            })
        }
        #[cfg(unix)]
        Err(e) if e.raw_os_error() == Some(libc::ELOOP) => {
            return Err(what("a loop of symbolic links"));
        }
        Err(e) => return Err(format!("cannot read scenario file {name}: {e}")),
    };
    if meta.is_dir() {
        return Err(what("a directory"));
    }
    if !meta.is_file() {
        #[cfg(unix)]
        {
            use std::os::unix::fs::FileTypeExt as _;
            let t = meta.file_type();
            let kind = if t.is_fifo() {
                "a FIFO (named pipe)"
            } else if t.is_char_device() {
                "a character device"
            } else if t.is_block_device() {
                "a block device"
            } else if t.is_socket() {
                "a socket"
            } else {
                "not a regular file"
            };
            return Err(what(kind));
        }
        #[cfg(not(unix))]
        return Err(what("not a regular file"));
    }
    if meta.len() > MAX_SCENARIO_BYTES {
        return Err(format!(
            "scenario file {name} is {} bytes; a scenario is at most {MAX_SCENARIO_BYTES} bytes of TOML",
            meta.len()
        ));
    }
    let text = std::fs::read_to_string(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::InvalidData {
            format!("scenario file {name} is not UTF-8 text (a TOML file is)")
        } else {
            format!("cannot read {name}: {e}")
        }
    })?;
    let mut s = scenario_from_text(&text).map_err(|e| format!("{name}: {e}"))?;
    // A `table` modulus names its CSV relative to the scenario file.
    s.load_files(path.parent().unwrap_or(Path::new("")))
        .map_err(|e| format!("{name}: {e}"))?;
    note(&format!("scenario: file {name}"));
    Ok(s)
}

/// The scenario of a TOML text; a `[control]` table (the feedback law of `acld
/// control` and `acld simulate`, read by `acld_control::spec`) is left to them.
fn scenario_from_text(text: &str) -> Result<Scenario, String> {
    if let Ok(mut t) = toml::from_str::<toml::Table>(text) {
        if t.remove("control").is_some() {
            return toml::Value::Table(t)
                .try_into::<Scenario>()
                .map_err(|e| format!("invalid scenario: {e}"));
        }
    }
    Scenario::from_toml_str(text).map_err(|e| e.to_string())
}

/// Applies the overrides and validates; with `--accuracy`, the sizes picked over
/// the scenario's [sweep] range.
pub fn layout(args: &ModelArgs) -> Result<Layout, String> {
    let base = base_layout(args)?;
    let (from, to) = scenario_range(&base);
    apply_accuracy(args, base, from, to)
}

/// The overrides applied and validated, without `--accuracy`.
fn base_layout(args: &ModelArgs) -> Result<Layout, String> {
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

/// The layout of the commands built on the GHM time-domain state space (`control`,
/// `simulate`, `tune`, `fit-controller`), which lives on the assumed modes: a
/// discretization not given explicitly (by `--discretization`, `--elements` or the
/// scenario's `[discretization]`) falls back to the assumed modes, said once on
/// stderr; explicit elements are refused, naming the flag or field.
pub fn state_space_layout(args: &ModelArgs, command: &str) -> Result<Layout, String> {
    use acld::core::layout::Method;
    let mut base = base_layout(args)?;
    if base.scenario().discretization.method == Method::Elements {
        if let Some(given) = discretization_given(args) {
            return Err(format!(
                "invalid input: {given} = elements; allowed: modes for `acld {command}` (its time-domain GHM state space is built on the assumed modes)"
            ));
        }
        base = acld::accuracy::on_assumed_modes(&base).map_err(|e| e.to_string())?;
        note(&format!(
            "note: acld {command} runs on the assumed modes {}/{} (its GHM state space is built on them), not the default finite elements; --discretization modes says so explicitly",
            base.scenario().modes.flexural,
            base.scenario().modes.longitudinal
        ));
    }
    let (from, to) = scenario_range(&base);
    apply_accuracy(args, base, from, to)
}

/// Where the elements were asked for explicitly, if they were: the flag or the
/// scenario file's `[discretization]` field (no embedded scenario names one).
fn discretization_given(args: &ModelArgs) -> Option<String> {
    if args.discretization.is_some() {
        return Some("`--discretization`".into());
    }
    if args.elements.is_some() {
        return Some("`--elements`".into());
    }
    if scenarios::names().any(|n| n == args.scenario) {
        return None;
    }
    let text = std::fs::read_to_string(&args.scenario).ok()?;
    let table = toml::from_str::<toml::Table>(&text).ok()?;
    let d = table.get("discretization")?.as_table()?;
    ["method", "elements"]
        .into_iter()
        .find(|k| d.contains_key(*k))
        .map(|k| format!("`discretization.{k}`"))
}

/// [`layout`] with `--accuracy` applied: the sizes picked for `from_hz..to_hz`
/// (a note says which; a warning when none of the ladder meets the tolerance).
pub fn layout_for(args: &ModelArgs, from_hz: f64, to_hz: f64) -> Result<Layout, String> {
    apply_accuracy(args, base_layout(args)?, from_hz, to_hz)
}

fn apply_accuracy(
    args: &ModelArgs,
    layout: Layout,
    from_hz: f64,
    to_hz: f64,
) -> Result<Layout, String> {
    let Some(tol) = args.accuracy else {
        return Ok(layout);
    };
    let sizing =
        acld::accuracy::pick_sizes(&layout, tol, from_hz, to_hz).map_err(|e| e.to_string())?;
    let label = acld::accuracy::label(&sizing.layout);
    if sizing.meets {
        note(&format!(
            "--accuracy {}: {label} (estimated relative error at most {:.1e}, at {} Hz, over {}..{} Hz)",
            fmt_num(tol),
            sizing.worst,
            fmt_num((sizing.worst_hz * 10.0).round() / 10.0),
            fmt_num(from_hz),
            fmt_num(to_hz)
        ));
    } else {
        eprintln!(
            "warning: --accuracy {}: even {label} (the largest tried) misses it: estimated relative error {:.1e} at {} Hz; try the other --discretization",
            fmt_num(tol),
            sizing.worst,
            fmt_num((sizing.worst_hz * 10.0).round() / 10.0)
        );
    }
    Ok(sizing.layout)
}

/// The scenario's default sweep range (for `--accuracy` where a command has no
/// frequencies of its own).
fn scenario_range(layout: &Layout) -> (f64, f64) {
    let r = layout.scenario().sweep;
    (r.from_hz, r.to_hz)
}

/// A temperature does nothing to a modulus without a shift law: say so.
fn warn_if_no_shift(s: &Scenario) {
    if !s
        .patches
        .iter()
        .any(|p| p.viscoelastic.modulus.shift().is_some())
    {
        note("note: no patch's modulus has a `wlf` or `arrhenius` shift: --temperature changes nothing");
    }
}

/// The scenario with every override but the temperature, not validated; an override
/// out of range is named by its flag.
fn scenario_with_overrides(args: &ModelArgs) -> Result<Scenario, String> {
    use acld::core::layout::{MAX_MODES, MAX_VOLTAGE};
    let mut s = load_scenario(&args.scenario)?;
    for (flag, n, field) in [
        (
            "--modes-flexural",
            args.modes_flexural,
            &mut s.modes.flexural,
        ),
        (
            "--modes-longitudinal",
            args.modes_longitudinal,
            &mut s.modes.longitudinal,
        ),
    ] {
        if let Some(n) = n {
            if n == 0 || n > MAX_MODES {
                return Err(format!(
                    "invalid input: `{flag}` = {n}; allowed: an integer from 1 to {MAX_MODES}"
                ));
            }
            *field = n;
        }
    }
    // `--modes-*` without `--discretization` means the assumed modes, as `[modes]` does.
    if args.discretization.is_none()
        && (args.modes_flexural.is_some() || args.modes_longitudinal.is_some())
    {
        s.discretization.method = acld::core::layout::Method::Modes;
    }
    if let Some(m) = args.discretization {
        s.discretization.method = match m {
            super::args::DiscretizationArg::Modes => acld::core::layout::Method::Modes,
            super::args::DiscretizationArg::Elements => acld::core::layout::Method::Elements,
        };
    }
    if let Some(n) = args.elements {
        let max = acld::core::fe::MAX_ELEMENTS;
        if n == 0 || n > max {
            return Err(format!(
                "invalid input: `--elements` = {n}; allowed: an integer from 1 to {max}"
            ));
        }
        if s.discretization.method != acld::core::layout::Method::Elements {
            return Err(format!(
                "invalid input: `--elements` = {n}; allowed: only with the elements (not with --discretization modes, --modes-* or a scenario on the assumed modes)"
            ));
        }
        s.discretization.elements = n;
    }
    if let Some(tol) = args.accuracy {
        if !(tol.is_finite() && (1e-8..=0.1).contains(&tol)) {
            return Err(format!(
                "invalid input: `--accuracy` = {}; allowed: a relative tolerance from 1e-8 to 0.1",
                fmt_num(tol)
            ));
        }
        let sized = [
            ("--modes-flexural", args.modes_flexural.is_some()),
            ("--modes-longitudinal", args.modes_longitudinal.is_some()),
            ("--elements", args.elements.is_some()),
        ];
        if let Some((flag, _)) = sized.iter().find(|(_, given)| *given) {
            return Err(format!(
                "invalid input: `--accuracy` with `{flag}`; allowed: one of them (--accuracy picks the sizes)"
            ));
        }
    }
    if let Some(list) = &args.patches {
        s = s
            .with_patch_extents(&parse_extents(list)?)
            .map_err(|e| e.to_string())?;
    }
    if let Some(v) = args.max_voltage {
        if !(v.is_finite() && (0.0..=MAX_VOLTAGE).contains(&v)) {
            return Err(format!(
                "invalid input: `--max-voltage` = {}; allowed: a finite voltage from 0 to {MAX_VOLTAGE:e} V (0 holds the patches at V = 0)",
                fmt_num(v)
            ));
        }
        s = s.with_max_voltage(Some(v));
    }
    if let Some(k) = &args.kinematics {
        s.beam.kinematics = k.parse().map_err(|_| {
            format!("invalid input: `--kinematics` = {k}; allowed: paper or layerwise")
        })?;
    }
    if !s.beam.kinematics.is_paper() {
        let (x0, x1) = s.beam.axial_fixed_ends();
        let end = |fixed: bool| if fixed { "fixed" } else { "free" };
        note(&format!(
            "kinematics: {} (host axial displacement {} at xi = 0, {} at xi = 1)",
            s.beam.kinematics,
            end(x0),
            end(x1)
        ));
    }
    Ok(s)
}

/// "0.05-0.25,0.55-0.75" -> [(0.05, 0.25), (0.55, 0.75)], each extent checked and
/// named by its place in the list (1 for the first), as `Layout::new` would name
/// the TOML field.
pub fn parse_extents(list: &str) -> Result<Vec<(f64, f64)>, String> {
    use acld::core::layout::{MAX_PATCHES, MIN_PATCH_LENGTH};
    let bad = |item: &str| {
        format!("invalid input: `--patches` item `{item}`; allowed: START-END in xi (0 <= START < END <= 1), comma separated, e.g. 0.05-0.25,0.55-0.75")
    };
    let extents = list
        .split(',')
        .map(|item| {
            let item = item.trim();
            let (a, b) = item.split_once('-').ok_or_else(|| bad(item))?;
            let a: f64 = a.trim().parse().map_err(|_| bad(item))?;
            let b: f64 = b.trim().parse().map_err(|_| bad(item))?;
            Ok((a, b))
        })
        .collect::<Result<Vec<_>, String>>()?;
    if extents.len() > MAX_PATCHES {
        return Err(format!(
            "invalid input: `--patches` has {} extents; allowed: at most {MAX_PATCHES} patches",
            extents.len()
        ));
    }
    for (k, &(a, b)) in extents.iter().enumerate() {
        let ok = a.is_finite()
            && b.is_finite()
            && (0.0..=1.0).contains(&a)
            && (0.0..=1.0).contains(&b)
            && b - a >= MIN_PATCH_LENGTH;
        if !ok {
            return Err(format!(
                "invalid input: `--patches` item {} = {}-{}; allowed: START-END in xi with 0 <= xi <= 1 and END > START by at least {MIN_PATCH_LENGTH:e}",
                k + 1,
                fmt_num(a),
                fmt_num(b)
            ));
        }
    }
    let mut order: Vec<usize> = (0..extents.len()).collect();
    order.sort_by(|&i, &j| extents[i].0.total_cmp(&extents[j].0));
    for w in order.windows(2) {
        let (i, j) = (w[0], w[1]);
        if extents[j].0 < extents[i].1 {
            return Err(format!(
                "invalid input: `--patches` item {} starts at {}; allowed: patches must not overlap: >= the end of item {} ({})",
                j + 1,
                fmt_num(extents[j].0),
                i + 1,
                fmt_num(extents[i].1)
            ));
        }
    }
    Ok(extents)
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
    if layout.scenario().discretization.method == acld::core::layout::Method::Modes
        && count > layout.scenario().modes.flexural
    {
        return Err(format!(
            "invalid input: `--count` = {count}; allowed: at most the flexural mode count N5 = {} (raise --modes-flexural)",
            layout.scenario().modes.flexural
        ));
    }
    let model = Model::new(&layout).map_err(|e| e.to_string())?;
    let modes = model.natural_frequencies(count).map_err(|e| {
        let hint = match &e {
            acld::core::AcldError::NoConvergence { .. } => format!(
                "\nhint: a treated beam's natural frequency is the fixed point f = f_n(G(f)) of the frequency-dependent modulus; with {} patch(es) it did not settle. The response does not need it: `acld sweep` shows the resonances as peaks; or try fewer, longer patches or a smaller --count",
                layout.patches().len()
            ),
            _ => String::new(),
        };
        format!("{e}{hint}")
    })?;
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
    let layout = layout_for(args, freq_hz, freq_hz)?;
    let ev = evaluator(&layout, solver, sound_power, strategies)?;
    if let Some(w) = acld::evaluate::basis_warning(&layout, freq_hz) {
        eprintln!("{w}");
    }
    let point = ev.evaluate(freq_hz).map_err(|e| e.to_string())?;
    let modes = layout.scenario().modes;
    let discretization = acld::accuracy::discretization_of(&layout);
    let sizes = acld::accuracy::label(&layout);
    let raise = match layout.scenario().discretization.method {
        acld::core::layout::Method::Modes => format!(
            "raise --modes-flexural / --modes-longitudinal (up to {}), use --discretization elements or --accuracy",
            acld::core::layout::MAX_MODES
        ),
        acld::core::layout::Method::Elements => format!(
            "raise --elements (up to {}) or use --accuracy",
            acld::core::fe::MAX_ELEMENTS
        ),
    };
    let estimate = point.max().and_then(|max| {
        let v: Vec<acld::core::c64> = max
            .voltages
            .iter()
            .map(|v| acld::core::c64::new(v.re, v.im))
            .collect();
        let p = point.strategies.passive();
        // Without an estimate (e.g. the reference is singular) the answer stands alone.
        acld::accuracy::estimate(
            &layout,
            freq_hz,
            p.loss_factor,
            max.loss_factor,
            &v,
            p.kinetic_energy_db,
        )
        .ok()
    });
    if let Some(e) = estimate.as_ref().filter(|e| !e.meets_target) {
        eprintln!(
            "warning: at {freq_hz} Hz the {} miss the 1e-4 target: estimated relative error {:.1e} (passive loss factor), {:.1e} (max loss factor), {:.1e} (voltages); {raise}",
            if discretization.elements.is_some() {
                format!("finite elements ({sizes})")
            } else {
                format!(
                    "assumed modes ({} flexural, {} longitudinal)",
                    modes.flexural, modes.longitudinal
                )
            },
            e.passive_loss_factor,
            e.max_loss_factor,
            e.max_voltages,
        );
    }
    if json {
        // The point's keys in their order, then the additions of issue 15.
        #[derive(serde::Serialize)]
        struct Doc<'a> {
            #[serde(flatten)]
            point: &'a acld::evaluate::PointResult,
            discretization: &'a acld::accuracy::Discretization,
            #[serde(skip_serializing_if = "Option::is_none")]
            error_estimate: Option<&'a acld::accuracy::ErrorEstimate>,
        }
        let doc = Doc {
            point: &point,
            discretization: &discretization,
            error_estimate: estimate.as_ref(),
        };
        println!(
            "{}",
            serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())?
        );
    } else {
        print!("{}", table(&point));
        if let Some(e) = &estimate {
            println!(
                "estimated relative error ({sizes} against finite elements, {} elements): passive {:.1e}, max {:.1e}, voltages {:.1e}, KE {:.1e} dB",
                e.reference_elements,
                e.passive_loss_factor,
                e.max_loss_factor,
                e.max_voltages,
                e.passive_kinetic_energy_db
            );
        }
    }
    Ok(())
}

/// A loss factor for the table: 5 significant digits, exponent form when small.
fn loss(x: f64) -> String {
    if x != 0.0 && x.abs() < 1e-3 {
        format!("{x:.4e}")
    } else {
        format!("{x:.5}")
    }
}

fn table(p: &PointResult) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "f = {} Hz", fmt_num(p.freq_hz));
    let mut rows: Vec<[String; 6]> = vec![[
        "strategy".into(),
        "V (V): |V| @ phase deg".into(),
        "loss factor".into(),
        "KE (dB)".into(),
        "SWL (dB)".into(),
        "d2eta/dVdV*".into(),
    ]];
    let mut failed = Vec::new();
    for (strategy, o) in p.strategies.all() {
        let name = strategy.key();
        match o {
            Outcome::Ok(r) => rows.push(strategy_row(name, r)),
            Outcome::Failed(error) => failed.push(format!("{name}: {error}")),
        }
    }
    let b = &p.bare;
    let eta = match b.loss_factor_source {
        "default" => format!("(no patch, eta_b = {} default)", fmt_num(b.loss_factor)),
        _ => format!("(no patch, eta_b = {} scenario)", fmt_num(b.loss_factor)),
    };
    rows.push([
        "bare".into(),
        eta,
        "-".into(),
        format!("{:.2}", b.kinetic_energy_db),
        opt(b.sound_power_db, &|x| format!("{x:.2}")),
        "-".into(),
    ]);
    // Each column as wide as its widest cell, so that any patch count lines up.
    let mut width = [0usize; 6];
    for r in &rows {
        for (w, c) in width.iter_mut().zip(r) {
            *w = (*w).max(c.chars().count());
        }
    }
    for r in &rows {
        let mut line = format!("{:<w$}", r[0], w = width[0]);
        for (c, w) in r.iter().zip(width).skip(1) {
            let _ = write!(line, "  {c:>w$}");
        }
        let _ = writeln!(s, "{}", line.trim_end());
    }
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

/// A cell of an optional number, `-` when absent.
fn opt(x: Option<f64>, f: &dyn Fn(f64) -> String) -> String {
    x.map(f).unwrap_or_else(|| "-".into())
}

fn strategy_row(name: &str, r: &StrategyResult) -> [String; 6] {
    let v: Vec<String> = r
        .voltages
        .iter()
        .map(|v| format!("{:.4} @ {:.1}", v.abs, v.im.atan2(v.re).to_degrees()))
        .collect();
    [
        name.into(),
        v.join(", "),
        loss(r.loss_factor),
        format!("{:.2}", r.kinetic_energy_db),
        opt(r.sound_power_db, &|x| format!("{x:.2}")),
        opt(r.second_variation_re, &|x| format!("{x:.3e}")),
    ]
}

/// The grid from the flags, each defaulting to the scenario's [sweep] (a flag's
/// --step or --points wins over the other from the TOML).
fn grid(layout: &Layout, range: &RangeArgs) -> Result<GridPlan, String> {
    let d = layout.scenario().sweep;
    let from_hz = range.from.unwrap_or(d.from_hz);
    let to_hz = range.to.unwrap_or(d.to_hz);
    let points = match (range.points, range.step) {
        (Some(n), _) => Some(n),
        (None, Some(_)) => None,
        (None, None) => d.points,
    };
    let grid = match points {
        Some(points) => Grid::Points {
            from_hz,
            to_hz,
            points,
            log: range.log || (range.points.is_none() && d.log),
        },
        None if range.log => {
            return Err(
                "invalid input: `--log` spaces --points; allowed: with --points N (or sweep.points in the scenario)".into(),
            )
        }
        None => Grid::Step {
            from_hz,
            to_hz,
            step_hz: range.step.unwrap_or(d.step_hz),
        },
    };
    let plan = grid.plan()?;
    let last = plan.at(plan.len() - 1);
    if last < to_hz {
        note(&format!(
            "note: the steps from {} Hz do not land on --to = {} Hz: the last frequency is {} Hz (--points N ends on --to)",
            fmt_num(from_hz),
            fmt_num(to_hz),
            fmt_num(last)
        ));
    }
    Ok(plan)
}

fn write_file(path: &Path, text: &str) -> Result<(), String> {
    sweep::write_atomic(path, text.as_bytes()).map_err(|e| cannot_write(path, &e))
}

fn cannot_write(path: &Path, e: &dyn std::fmt::Display) -> String {
    format!("cannot write {}: {e}", shown_path(path))
}

fn shown_path(path: &Path) -> String {
    if path.as_os_str() == "-" {
        "standard output".into()
    } else {
        path.display().to_string()
    }
}

/// A table streamed to its output: header, rows as they come, then the commit.
struct Table {
    out: acld::output::Output,
    format: Format,
    rows: usize,
    line: String,
}

impl Table {
    fn create(path: &Path, format: Format, header: &[String]) -> Result<Table, String> {
        let out = acld::output::Output::create(path).map_err(|e| cannot_write(path, &e))?;
        let mut t = Table {
            out,
            format,
            rows: 0,
            line: String::new(),
        };
        match format {
            Format::Csv => sweep::push_line(&mut t.line, header),
            Format::Json => t.line.push('['),
        }
        t.flush_line().map_err(|e| cannot_write(path, &e))?;
        Ok(t)
    }

    fn csv(&mut self, cells: &[String]) -> std::io::Result<()> {
        sweep::push_line(&mut self.line, cells);
        self.rows += 1;
        self.flush_line()
    }

    fn json(&mut self, v: &serde_json::Value) -> std::io::Result<()> {
        self.line
            .push_str(if self.rows == 0 { "\n" } else { ",\n" });
        self.line.push_str(&v.to_string());
        self.rows += 1;
        self.flush_line()
    }

    fn flush_line(&mut self) -> std::io::Result<()> {
        self.out.write_all(self.line.as_bytes())?;
        self.line.clear();
        Ok(())
    }

    fn commit(mut self, path: &Path) -> Result<(), String> {
        if self.format == Format::Json {
            self.line.push_str("\n]\n");
            self.flush_line().map_err(|e| cannot_write(path, &e))?;
        }
        self.out.commit().map_err(|e| cannot_write(path, &e))
    }
}

pub fn sweep(
    args: &ModelArgs,
    range: &RangeArgs,
    solver: Option<String>,
    sound_power: bool,
    strategies: &StrategyArgs,
    output: &OutputArgs,
) -> Result<(), String> {
    if let Some(t) = args.temperature.as_deref().filter(|t| t.contains(':')) {
        return temperature_sweep(args, t, range, solver, sound_power, strategies, output);
    }
    let base = base_layout(args)?;
    let plan = grid(&base, range)?;
    let (first, last) = (plan.at(0), plan.at(plan.len() - 1));
    let layout = apply_accuracy(args, base, first, last)?;
    let ev = evaluator(&layout, solver, sound_power, strategies)?;
    if let Some(w) = acld::evaluate::basis_warning(&layout, last) {
        eprintln!("{w}");
    }
    let start = std::time::Instant::now();
    let n_patches = ev.model().n_patches();
    let extras = sweep::strategies_of_evaluator(&ev);
    let out = &output.out;
    let mut header = sweep::csv_header_with(n_patches, sound_power, &extras);
    header.extend(sweep::estimate_header());
    let mut table = Table::create(out, output.format, &header)?;
    let tol = args.accuracy.unwrap_or(acld::accuracy::TARGET_RELATIVE);
    let mut worst: Option<(f64, f64)> = None;
    let pb = acld::progress::Progress::new(plan.len() as u64, "frequencies", !quiet());
    pb.set_message("sweep");
    let mut failures = std::collections::BTreeMap::<String, usize>::new();
    sweep::run_chunked(&ev, &plan, &|| pb.inc(1), |row| {
        sweep::tally_failures(row, &mut failures);
        if let Some(e) = row.point().and_then(|p| p.estimate.as_ref()) {
            if worst.is_none_or(|(w, _)| e.worst() > w) {
                worst = Some((e.worst(), row.freq_hz));
            }
        }
        match output.format {
            Format::Csv => table.csv(&{
                let mut cells = sweep::csv_record_with(row, n_patches, sound_power, &extras);
                cells.extend(sweep::estimate_cells(row));
                cells
            }),
            Format::Json => table.json(&sweep::json_row(row)),
        }
    })
    .map_err(|e| cannot_write(out, &e))?;
    pb.finish_and_clear();
    let rows = table.rows;
    table.commit(out)?;
    let (eta_b, source) = acld::evaluate::bare_loss_factor(layout.scenario());
    note(&format!(
        "wrote {} ({rows} frequencies, {} to {} Hz, max by `{}`, bare beam eta_b = {} ({}), {:.2} s)",
        shown_path(out),
        fmt_num(first),
        fmt_num(last),
        ev.solver_name(),
        fmt_num(eta_b),
        if source == "default" { "default: beam.loss_factor is 0" } else { "the scenario's beam.loss_factor" },
        start.elapsed().as_secs_f64()
    ));
    if let Some(f) = sweep::failure_text(&failures) {
        note(&format!("note: {f} (empty cells; see the status columns)"));
    }
    // Left out with --quiet (the est_rel_err_* columns carry it on every row), as
    // a default sweep on 12/12 modes would always say it.
    if let Some((w, at)) = worst.filter(|(w, _)| *w > tol) {
        note(&format!(
            "warning: the {} miss the {} target: estimated relative error up to {w:.1e} (loss factors, voltages) at {} Hz (column est_rel_err_*); {}",
            acld::accuracy::label(&layout),
            fmt_num(tol),
            fmt_num(at),
            if args.accuracy.is_some() {
                "the sizes were picked at 9 check frequencies; the grid finds a worse one: tighten --accuracy or use the other --discretization"
            } else {
                "raise the sizes, use --discretization elements or --accuracy TOL"
            }
        ));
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
    solver: Option<String>,
    sound_power: bool,
    strategies: &StrategyArgs,
    output: &OutputArgs,
) -> Result<(), String> {
    use acld::temperature_map as tm;
    let out = &output.out;
    if output.format != Format::Csv || out.as_os_str() == "-" {
        return Err("invalid input: `--temperature FROM:TO:STEP` writes a CSV file and the carpet figure beside it; allowed: --out FILE.csv with --format csv".into());
    }
    let temps = tm::parse_temperatures(temperatures)?;
    let s = scenario_with_overrides(args)?;
    warn_if_no_shift(&s);
    // Validated at the first temperature: the grid and the flags' errors come first.
    let first = Layout::new(s.clone().with_temperature(temps[0]))
        .map_err(|e| format!("at --temperature {}: {e}", temps[0]))?;
    let plan = grid(&first, range)?;
    let freqs: Vec<f64> = (0..plan.len()).map(|i| plan.at(i)).collect();
    let extras = acld::strategies::parse_list(&strategies.strategies, strategies.at)?;
    let opts = EvaluatorOptions {
        solver,
        sound_power,
    };
    let start = std::time::Instant::now();
    let pb =
        acld::progress::Progress::new((freqs.len() * temps.len()) as u64, "frequencies", !quiet());
    let map = tm::run(&s, &temps, &freqs, &opts, &extras, true, &|| pb.inc(1))?;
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
    note(&format!(
        "wrote {} and {} ({} temperatures x {} frequencies, {} to {} Hz, {:.2} s)",
        out.display(),
        svg.display(),
        temps.len(),
        freqs.len(),
        freqs[0],
        freqs[freqs.len() - 1],
        start.elapsed().as_secs_f64()
    ));
    Ok(())
}

/// Whether every retained mode shape vanishes at `xi` (a support of this beam).
fn at_support(model: &Model, xi: f64) -> bool {
    let modes = model.modes();
    (0..modes.count()).all(|m| modes.eval(m, xi)[0].abs() < 1e-9)
}

pub fn frf(
    args: &ModelArgs,
    at: f64,
    range: &RangeArgs,
    output: &OutputArgs,
) -> Result<(), String> {
    let layout = layout(args)?;
    let plan = grid(&layout, range)?;
    let model = Model::new(&layout).map_err(|e| e.to_string())?;
    if !(at.is_finite() && (0.0..=1.0).contains(&at)) {
        return Err(format!(
            "invalid input: `--at` = {}; allowed: a position xi = x/a from 0 to 1",
            fmt_num(at)
        ));
    }
    if at_support(&model, at) {
        eprintln!(
            "warning: --at {} is a support of the {} beam: w = 0 there, and what the table holds is rounding noise; pick a point between the supports",
            fmt_num(at),
            layout.scenario().beam.boundary
        );
    }
    if let Some(w) = acld::evaluate::basis_warning(&layout, plan.at(plan.len() - 1)) {
        eprintln!("{w}");
    }
    let out = &output.out;
    let mut table = Table::create(out, output.format, &sweep::frf_csv_header(at))?;
    let pb = acld::progress::Progress::new(plan.len() as u64, "frequencies", !quiet());
    pb.set_message("frf");
    sweep::frf_chunked(&model, at, &plan, &|| pb.inc(1), |row| {
        match output.format {
            Format::Csv => table.csv(&sweep::frf_csv_record(row)),
            Format::Json => table.json(&sweep::frf_json_row(row)),
        }
    })?
    .map_err(|e| cannot_write(out, &e))?;
    pb.finish_and_clear();
    let rows = table.rows;
    table.commit(out)?;
    note(&format!(
        "wrote {} ({rows} frequencies, displacement at xi = {} per volt and per pascal)",
        shown_path(out),
        fmt_num(at)
    ));
    Ok(())
}

/// Most frequencies per scenario `reproduce` computes: it holds every row for its
/// figures and summaries (about 2 kB each, four scenarios).
pub const REPRODUCE_MAX_POINTS: usize = 100_000;

/// The strategy comparison needs the minimizers of acld-multi: without the `multi`
/// feature it is left out, and said so.
fn strategies_in_this_build(asked: bool) -> bool {
    if asked && !cfg!(feature = "multi") {
        note("note: the strategy comparison (min-ke, min-power) needs the cargo feature `multi`; left out");
        return false;
    }
    asked
}

pub fn study(
    args: &ModelArgs,
    range: &RangeArgs,
    out: &Path,
    strategies: bool,
    sections: bool,
) -> Result<(), String> {
    let strategies = strategies_in_this_build(strategies);
    let layout = layout(args)?;
    let temperature_c = args
        .temperature
        .as_deref()
        .and_then(|t| t.trim().parse::<f64>().ok());
    let d = layout.scenario().sweep;
    let start = std::time::Instant::now();
    let opts = acld::report::StudyOptions {
        out_dir: out.to_path_buf(),
        from_hz: range.from.unwrap_or(d.from_hz),
        to_hz: range.to.unwrap_or(d.to_hz),
        step_hz: range.step.unwrap_or(d.step_hz),
        progress: !quiet(),
        strategies,
        temperature_c,
        sections: if sections {
            acld::report::Sections::ALL
        } else {
            acld::report::Sections::NONE
        },
    };
    let done = acld::report::study(&layout, &opts)?;
    println!(
        "wrote {} files into {} in {:.2} s:",
        done.files.len(),
        out.display(),
        start.elapsed().as_secs_f64()
    );
    for f in &done.files {
        println!("  {}", f.display());
    }
    if let Some(f) = done
        .summary
        .scenarios
        .first()
        .and_then(|s| s.failures.as_ref())
    {
        note(&format!("note: {f} (empty cells; see the status columns)"));
    }
    println!("read {} first", out.join("report.md").display());
    Ok(())
}

pub fn reproduce(
    out: &Path,
    step: f64,
    strategies: bool,
    progress: bool,
    temperature_c: Option<f64>,
    sections: bool,
) -> Result<(), String> {
    let strategies = strategies_in_this_build(strategies);
    let start = std::time::Instant::now();
    if let Some(t) = temperature_c {
        // The first shifted modulus validates it (a WLF pole is refused, naming the flag).
        acld::core::Layout::new(
            acld::report::materials::with_wlf_modulus(
                &scenarios::builtin("paper-ss").map_err(|e| e.to_string())?,
            )?
            .with_temperature(t),
        )
        .map_err(|e| e.to_string().replace("`temperature_c`", "`--temperature`"))?;
        note("note: the embedded scenarios' Eq. 24 modulus has no shift law: --temperature leaves their sweeps as they are and adds its temperature to the temperature section (a WLF-shifted modulus)");
    }
    let opts = acld::report::ReproduceOptions {
        out_dir: out.to_path_buf(),
        step_hz: step,
        progress,
        strategies,
        temperature_c,
        sections: if sections {
            acld::report::Sections::ALL
        } else {
            acld::report::Sections::NONE
        },
        ..Default::default()
    };
    let plan = Grid::Step {
        from_hz: opts.from_hz,
        to_hz: opts.to_hz,
        step_hz: step,
    }
    .plan()?;
    if plan.len() > REPRODUCE_MAX_POINTS {
        return Err(format!(
            "invalid input: `--step` = {} gives {} frequencies per scenario; allowed: a step >= {} Hz (at most {REPRODUCE_MAX_POINTS} frequencies from {} to {} Hz; reproduce keeps every row for its figures; `acld sweep` streams any number to a file)",
            fmt_num(step),
            plan.len(),
            fmt_num((opts.to_hz - opts.from_hz) / (REPRODUCE_MAX_POINTS - 1) as f64),
            fmt_num(opts.from_hz),
            fmt_num(opts.to_hz)
        ));
    }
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
    if let Some(at) = strategies.at {
        if !extras
            .iter()
            .any(|o| matches!(o, acld::strategies::Objective::Displacement(_)))
        {
            return Err(format!(
                "invalid input: `--at` = {}; allowed: only with min-disp in --strategies (it is the point whose displacement min-disp minimizes)",
                fmt_num(at)
            ));
        }
    }
    Ok(Evaluator::new(
        layout,
        EvaluatorOptions {
            solver,
            sound_power,
        },
    )?
    .with_strategies(&extras)?
    .with_estimate()?)
}
