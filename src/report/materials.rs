//! The materials section (issue 18): the passive and maximum loss factors against
//! temperature. In `reproduce` each paper beam gets the WLF-shifted ISD 112 modulus
//! of `examples/materials/paper-ss-wlf.toml` (Eq. 24 taken at 20 C, the WLF 1955
//! constants: an illustration, not data measured on ISD 112); in `study` the
//! scenario's own modulus, when it has a shift law. Per scenario: the carpet figure
//! (as `acld sweep --temperature`), the long-format CSV, and the band means and
//! peaks per temperature with the band of temperatures where the treatment works.

use super::{Context, Out, Subject};
use crate::evaluate::EvaluatorOptions;
use crate::sweep::Grid;
use crate::temperature_map as tm;
use acld_core::Scenario;
use std::fmt::Write as _;

/// The example scenario whose modulus the paper beams get.
const WLF_EXAMPLE: &str = include_str!("../../examples/materials/paper-ss-wlf.toml");

/// Temperatures of the map (C); `--temperature` adds one.
pub const TEMPERATURES_C: [f64; 7] = [0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0];

/// Equally spaced frequencies of each temperature's sweep (the carpet's axis is linear).
pub const POINTS: usize = 100;

/// Share of the best band-mean maximum loss factor that counts as "still works".
pub const WORKING_SHARE: f64 = 0.5;

/// `scenario` with every patch's viscoelastic modulus replaced by the example's
/// WLF-shifted ISD 112.
pub fn with_wlf_modulus(scenario: &Scenario) -> Result<Scenario, String> {
    let example = Scenario::from_toml_str(WLF_EXAMPLE).map_err(|e| e.to_string())?;
    let modulus = example
        .patches
        .first()
        .ok_or("the WLF example has no patch")?
        .viscoelastic
        .modulus
        .clone();
    let mut s = scenario.clone();
    for p in &mut s.patches {
        p.viscoelastic.modulus = modulus.clone();
    }
    Ok(s)
}

/// The section's markdown (and per scenario the carpet and the map's CSV).
pub fn section(ctx: &Context, out: &mut Out) -> Result<String, String> {
    if !ctx.opts.sections.materials {
        return Ok(String::new());
    }
    let mut temps = TEMPERATURES_C.to_vec();
    if let Some(t) = ctx.opts.temperature_c {
        if !temps.iter().any(|x| (x - t).abs() < 1e-9) {
            temps.push(t);
            temps.sort_by(f64::total_cmp);
        }
    }
    let from_hz = ctx.opts.from_hz.max(1.0);
    let freqs = Grid::Points {
        from_hz,
        to_hz: ctx.opts.to_hz,
        points: POINTS,
        log: false,
    }
    .frequencies()?;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\n## Temperature: the loss factors of a shifted modulus\n"
    );
    if ctx.reproduce {
        let _ = writeln!(
            md,
            "A damping polymer's modulus moves by orders of magnitude with temperature. Here each paper beam's \
             viscoelastic layer gets the modulus of `examples/materials/paper-ss-wlf.toml`: the paper's Eq. 24 fit of \
             ISD 112 taken as the modulus at 20 C, shifted by the WLF law with the constants of Williams, Landel and \
             Ferry (1955), C1 = 8.86, C2 = 101.6 K. These constants are WLF's for their own reference temperature, not \
             a measurement of ISD 112: the section shows how the treatment's loss factors move with temperature, it does \
             not predict them for ISD 112 (`docs/materials.md`).\n"
        );
    } else {
        let _ = writeln!(
            md,
            "The scenario's own modulus and its shift law (`docs/materials.md`).\n"
        );
    }
    let _ = writeln!(
        md,
        "Each temperature: {POINTS} equally spaced frequencies from {} to {} Hz, every patch at that temperature, no sound power. \
         The means are over these frequencies; \"works\" is a band-mean maximum loss factor of at least {}% of its best.{}\n",
        from_hz,
        ctx.opts.to_hz,
        WORKING_SHARE * 100.0,
        ctx.opts
            .temperature_c
            .map(|t| format!(" `--temperature {t}` adds {t} C to the temperatures."))
            .unwrap_or_default()
    );
    let mut any = false;
    for s in &ctx.subjects {
        let scenario = if ctx.reproduce {
            with_wlf_modulus(s.layout.scenario())?
        } else if s
            .layout
            .scenario()
            .patches
            .iter()
            .any(|p| p.viscoelastic.modulus.shift().is_some())
        {
            s.layout.scenario().clone()
        } else {
            continue;
        };
        any = true;
        md.push_str(&subject(
            s,
            &scenario,
            &temps,
            ctx.opts.temperature_c,
            &freqs,
            out,
        )?);
    }
    if !any {
        let _ = writeln!(
            md,
            "No patch's modulus has a `wlf` or `arrhenius` shift: the loss factors do not depend on temperature.\n"
        );
    }
    Ok(md)
}

fn subject(
    s: &Subject,
    scenario: &Scenario,
    temps: &[f64],
    asked: Option<f64>,
    freqs: &[f64],
    out: &mut Out,
) -> Result<String, String> {
    let options = EvaluatorOptions {
        sound_power: false,
        ..Default::default()
    };
    let map = tm::run(scenario, temps, freqs, &options, &[], false, &|| ())?;
    let n = scenario.patches.len();
    out.write(
        &format!("{}temperature-map.csv", s.dir),
        tm::csv(&map, n, false).as_bytes(),
    )?;
    let fig = format!("{}temperature-carpet.svg", s.dir);
    // Every other temperature (and the one asked for) in the figure, so that its
    // legend stays small; the table and the CSV have them all.
    let drawn: Vec<tm::TemperatureSweep> = map
        .iter()
        .enumerate()
        .filter(|(i, m)| i % 2 == 0 || asked.is_some_and(|t| (t - m.temperature_c).abs() < 1e-9))
        .map(|(_, m)| tm::TemperatureSweep {
            temperature_c: m.temperature_c,
            rows: m.rows.clone(),
        })
        .collect();
    let carpet = tm::carpet(
        &format!(
            "Loss factor against frequency and temperature, {}, WLF-shifted modulus",
            s.label
        ),
        &drawn,
    );
    out.figure(&fig, &carpet)?;
    let rows = tm::summary(&map);
    let mut md = String::new();
    let _ = writeln!(md, "### {}\n\n![{}]({fig})\n", s.label, s.label);
    let _ = writeln!(
        md,
        "| temperature (C) | passive, mean | maximum, mean | passive, peak | maximum, peak |\n|---|---|---|---|---|"
    );
    for r in &rows {
        let _ = writeln!(
            md,
            "| {} | {:.4} | {:.4} | {:.4} | {:.4} |",
            r.temperature_c, r.passive_mean, r.max_mean, r.passive_peak, r.max_peak
        );
    }
    match tm::working_band(&rows, WORKING_SHARE) {
        Some((a, b)) => {
            let _ = writeln!(
                md,
                "\nThe treatment works (maximum loss factor at least {}% of its best band mean) from {a} to {b} C \
                 of the temperatures computed.\n",
                WORKING_SHARE * 100.0
            );
        }
        None => {
            let _ = writeln!(md, "\nNo temperature had a solved frequency.\n");
        }
    }
    Ok(md)
}
