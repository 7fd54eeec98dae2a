//! `acld material fit` and `acld material show`.

use acld::core::tabulated::{parse_csv, TableModulus};
use acld::core::temperature::{Arrhenius, TemperatureShift, Wlf};
use acld::core::viscoelastic::ModulusModel;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A material file: `[modulus]` (what a scenario's `modulus = {..}` holds) and, when
/// written by `acld material fit`, `[fit]`.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialFile {
    /// The modulus.
    pub modulus: ModulusModel,
    /// How it was fitted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit: Option<FitInfo>,
}

/// The `[fit]` table.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitInfo {
    /// The data file (absolute path).
    pub data: String,
    /// `fractional` or `ghm:N`.
    pub model: String,
    /// RMS of the log residuals (ln G' and ln eta, every point).
    pub rms_log_residual: f64,
    /// Largest absolute log residual.
    pub max_log_residual: f64,
    /// Data points.
    pub points: usize,
}

#[cfg_attr(not(feature = "material"), allow(dead_code))]
fn parse_list<const N: usize>(text: &str, flag: &str, what: &str) -> Result<[f64; N], String> {
    let v: Vec<f64> = text
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("invalid input: `{flag}` = {text}; allowed: {what}"))?;
    v.try_into()
        .map_err(|_| format!("invalid input: `{flag}` = {text}; allowed: {what}"))
}

/// The shift law from `--wlf C1,C2,T_REF_C` or `--arrhenius EA,T_REF_C`, checked.
#[cfg_attr(not(feature = "material"), allow(dead_code))]
pub fn shift_from_flags(
    wlf: Option<&str>,
    arrhenius: Option<&str>,
) -> Result<Option<TemperatureShift>, String> {
    let s = match (wlf, arrhenius) {
        (Some(_), Some(_)) => {
            return Err(
                "invalid input: `--wlf` and `--arrhenius` both given; allowed: one shift law"
                    .into(),
            )
        }
        (Some(w), None) => {
            let [c1, c2, t_ref_c] =
                parse_list::<3>(w, "--wlf", "C1,C2,T_REF_C, e.g. 8.86,101.6,20")?;
            TemperatureShift::Wlf(Wlf { c1, c2, t_ref_c })
        }
        (None, Some(a)) => {
            let [activation_energy_j_mol, t_ref_c] =
                parse_list::<2>(a, "--arrhenius", "EA_J_MOL,T_REF_C, e.g. 2e5,20")?;
            TemperatureShift::Arrhenius(Arrhenius {
                activation_energy_j_mol,
                t_ref_c,
            })
        }
        (None, None) => return Ok(None),
    };
    s.validate("shift").map_err(|e| e.to_string())?;
    Ok(Some(s))
}

/// `acld material fit`.
#[cfg(feature = "material")]
pub fn fit(
    data: &Path,
    model: &str,
    temperature_column: bool,
    shift: Option<TemperatureShift>,
    out: &Path,
) -> Result<(), String> {
    use acld::material::{fit, FitModel};
    let fm = FitModel::parse(model, "--model").map_err(|e| e.to_string())?;
    acld::output::note_input(data, &format!("the data file {}", data.display()));
    acld::output::destination(out)
        .map_err(|e| format!("cannot write `--out` {}: {e}", out.display()))?;
    let text = std::fs::read_to_string(data)
        .map_err(|e| format!("cannot read {}: {e}", data.display()))?;
    let rows =
        parse_csv(&text, &data.display().to_string(), "DATA.csv").map_err(|e| e.to_string())?;
    let has_t = rows.first().is_some_and(|r| r.temperature_c.is_some());
    match (has_t, temperature_column, shift.is_some()) {
        (true, false, _) => return Err(format!(
            "{} has a temperature_c column: pass --temperature-column with --wlf C1,C2,T_REF_C or --arrhenius EA,T_REF_C to reduce it to one master curve",
            data.display()
        )),
        (false, true, _) => return Err(format!(
            "invalid input: `--temperature-column`; {} has no temperature_c column",
            data.display()
        )),
        (true, true, false) => return Err(
            "invalid input: `--temperature-column` needs a shift law: --wlf C1,C2,T_REF_C or --arrhenius EA,T_REF_C".into()
        ),
        _ => {}
    }
    let start = std::time::Instant::now();
    let f = fit(&rows, fm, shift.as_ref().filter(|_| has_t)).map_err(|e| e.to_string())?;
    let abs = std::fs::canonicalize(data).unwrap_or_else(|_| data.to_path_buf());
    let file = MaterialFile {
        modulus: f.model.clone(),
        fit: Some(FitInfo {
            data: abs.display().to_string(),
            model: model.trim().to_string(),
            rms_log_residual: f.rms_residual,
            max_log_residual: f.max_residual,
            points: rows.len(),
        }),
    };
    let body = toml::to_string(&file).map_err(|e| e.to_string())?;
    let text = format!(
        "# Fitted by `acld material fit {} --model {model}` (least squares on ln G' and ln eta).\n# Use [modulus] as a scenario's `modulus = {{ .. }}`.\n{body}",
        data.display()
    );
    acld::sweep::write_atomic(out, text.as_bytes())
        .map_err(|e| format!("cannot write `--out` {}: {e}", out.display()))?;
    let say = report_to(out);
    say(format!(
        "fitted {model} to {} ({}, best after {}, {:.2} s): rms log residual {:.3e}, largest {:.3e}",
        super::commands::plural(rows.len(), "point"),
        super::commands::plural(f.starts, "start"),
        super::commands::plural(f.iterations, "iteration"),
        start.elapsed().as_secs_f64(),
        f.rms_residual,
        f.max_residual
    ));
    say(format!("wrote {}", out.display()));
    Ok(())
}

/// Where the messages of a command writing `out` go: standard output, unless the
/// result itself goes there (`--out -`, /dev/stdout), then standard error.
fn report_to(out: &Path) -> fn(String) {
    match acld::output::destination(out) {
        Ok(acld::output::Destination::Stdout) => |s| eprintln!("{s}"),
        _ => |s| println!("{s}"),
    }
}

/// The CSV file of a `table` modulus (shifted or not), if it names one.
fn table_file(m: &ModulusModel) -> Option<&str> {
    match m {
        ModulusModel::Table(t) => t.file.as_deref(),
        ModulusModel::Shifted(s) => match &s.base {
            ModulusModel::Table(t) => t.file.as_deref(),
            _ => None,
        },
        _ => None,
    }
}

/// Reads a material file (its table's CSV relative to it).
pub fn read_material(path: &Path) -> Result<MaterialFile, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    acld::output::note_input(path, &format!("the material file {}", path.display()));
    let mut m: MaterialFile =
        toml::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let dir = path.parent().unwrap_or(Path::new(""));
    if let Some(file) = table_file(&m.modulus) {
        acld::output::note_input(
            &dir.join(file),
            &format!("the modulus table {file} of {}", path.display()),
        );
    }
    m.modulus
        .load_files(dir, "modulus")
        .and_then(|_| m.modulus.validate("modulus"))
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(m)
}

/// `acld material show`.
pub fn show(
    path: &Path,
    freq_hz: Option<f64>,
    temperature_c: Option<f64>,
    json: bool,
    out: Option<PathBuf>,
) -> Result<(), String> {
    let m = read_material(path)?;
    let Some(f) = freq_hz else {
        if temperature_c.is_some() {
            return Err("invalid input: `--temperature` needs `--freq` (the figure is over reduced frequency)".into());
        }
        return figure(path, &m, out);
    };
    acld::core::layout::check_frequency("--freq", f).map_err(|e| e.to_string())?;
    if temperature_c.is_some() && m.modulus.shift().is_none() && !super::commands::quiet() {
        eprintln!(
            "note: the modulus has no `wlf` or `arrhenius` shift: --temperature changes nothing"
        );
    }
    let a = m
        .modulus
        .shift_factor(temperature_c, "--temperature")
        .map_err(|e| e.to_string())?;
    let g = m.modulus.at(f, temperature_c).map_err(|e| e.to_string())?;
    if json {
        println!(
            "{}",
            serde_json::json!({
                "storage_pa": g.re,
                "loss_factor": g.im / g.re,
                "freq_hz": f,
                "temperature_c": temperature_c,
                "reduced_freq_hz": f * a,
            })
        );
    } else {
        println!(
            "f = {f} Hz{}: G' = {:.6e} Pa, loss factor = {:.6}",
            temperature_c.map_or(String::new(), |t| format!(
                " at {t} C (reduced {:.6e} Hz)",
                f * a
            )),
            g.re,
            g.im / g.re
        );
    }
    Ok(())
}

fn figure(path: &Path, m: &MaterialFile, out: Option<PathBuf>) -> Result<(), String> {
    use acld::core::viscoelastic::ShearModulus;
    let shift = m.modulus.shift().copied();
    // The data: the fit's, or the table itself; reduced to T_ref.
    let mut data = Vec::new();
    if let Some(fit) = &m.fit {
        let text = std::fs::read_to_string(&fit.data)
            .map_err(|e| format!("cannot read the fit's data {}: {e}", fit.data))?;
        for r in parse_csv(&text, &fit.data, "fit.data").map_err(|e| e.to_string())? {
            let a = match (r.temperature_c, &shift) {
                (Some(t), Some(s)) => s
                    .shift_factor(t, "fit.data temperature_c")
                    .map_err(|e| e.to_string())?,
                _ => 1.0,
            };
            data.push((r.freq_hz * a, r.storage_pa, r.loss_factor));
        }
    } else if let ModulusModel::Table(t) = m.modulus.base() {
        data.extend(table_points(t, shift.as_ref())?);
    }
    let (lo, hi) = if data.is_empty() {
        (1e-2, 1e6)
    } else {
        let lo = data.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
        let hi = data.iter().map(|p| p.0).fold(0.0, f64::max);
        match m.modulus.base() {
            ModulusModel::Table(_) => (lo, hi),
            _ => (lo / 10.0, hi * 10.0),
        }
    };
    let model: Vec<(f64, f64, f64)> = (0..=400)
        .map(|i| lo * (hi / lo).powf(i as f64 / 400.0))
        .map(|f| {
            let g = m.modulus.base().modulus(2.0 * std::f64::consts::PI * f);
            (f, g.re, g.im / g.re)
        })
        .collect();
    let fig = acld::material_plot::MaterialFigure {
        title: format!("{}: {}", path.display(), describe(&m.modulus)),
        model,
        data,
        t_ref_c: shift.map(|s| s.t_ref_c()),
    };
    let svg = acld::material_plot::render(&fig)?;
    let out = out.unwrap_or_else(|| path.with_extension("svg"));
    acld::sweep::write_atomic(&out, svg.as_bytes())
        .map_err(|e| format!("cannot write `--out` {}: {e}", out.display()))?;
    report_to(&out)(format!("wrote {}", out.display()));
    Ok(())
}

fn table_points(
    t: &TableModulus,
    shift: Option<&TemperatureShift>,
) -> Result<Vec<(f64, f64, f64)>, String> {
    t.rows()
        .iter()
        .map(|r| {
            let a = match (r.temperature_c, shift) {
                (Some(t), Some(s)) => s
                    .shift_factor(t, "temperature_c")
                    .map_err(|e| e.to_string())?,
                _ => 1.0,
            };
            Ok((r.freq_hz * a, r.storage_pa, r.loss_factor))
        })
        .collect()
}

fn describe(m: &ModulusModel) -> String {
    let base = match m.base() {
        ModulusModel::PaperEq24(_) => "paper Eq. 24".to_string(),
        ModulusModel::Constant(_) => "constant".into(),
        ModulusModel::Ghm(g) => format!("GHM, {} term(s)", g.terms.len()),
        ModulusModel::Fractional(_) => "fractional derivative".into(),
        ModulusModel::Table(t) => format!("table, {} rows", t.rows().len()),
        _ => "model".into(),
    };
    match m.shift() {
        Some(s) => format!("{base}, {} shift", s.key()),
        None => base,
    }
}
