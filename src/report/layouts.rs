//! The best-layouts section (issue 19): for each scenario of the report and each
//! objective (band-averaged sound power under the min-power control, band-averaged
//! kinetic energy under the min-KE control), a short global search of acld-design
//! (as `acld optimize`) for one and two patches of the scenario's own total
//! coverage, against the scenario's own layout (the paper's single centred patch).
//! The run is kept short and repeatable: a fixed seed and a small budget, stated in
//! the text; `layouts.json` has every row. Needs the `design` feature.

use super::{Context, Out};

/// The search's seed.
pub const SEED: u64 = 1;
/// Population of the particle swarm.
pub const POPULATION: usize = 8;
/// Generations at most.
pub const GENERATIONS: usize = 4;
/// Nelder-Mead iterations of the polish at most.
pub const POLISH: u64 = 8;
/// Frequency points of the band.
pub const POINTS: usize = 20;
/// The band (Hz), capped by the report's grid.
pub const BAND_HZ: (f64, f64) = (20.0, 500.0);

/// The section's markdown (and `layouts.json`).
#[cfg(feature = "design")]
pub fn section(ctx: &Context, out: &mut Out) -> Result<String, String> {
    use acld_design::{search, Coverage, Design, Objective, SearchOptions};
    use std::fmt::Write as _;
    if !ctx.opts.sections.layouts || ctx.subjects.is_empty() {
        return Ok(String::new());
    }
    let band_hz = (
        BAND_HZ.0.max(ctx.opts.from_hz),
        BAND_HZ.1.min(ctx.opts.to_hz),
    );
    if band_hz.0 >= band_hz.1 {
        return Ok(String::new());
    }
    let options = SearchOptions {
        seed: SEED,
        population: POPULATION,
        generations: GENERATIONS,
        polish_iterations: POLISH,
        ..SearchOptions::default()
    };
    let mut md = String::new();
    let counts_text = if ctx.reproduce {
        "one and two patches whose total length is the scenario's own coverage"
    } else {
        "as many patches as the scenario has, of its own total length"
    };
    let own_text = if ctx.reproduce {
        "the paper's single patch: xi 0.3-0.7 on the simply supported and clamped beams, 0-0.4 on the cantilever"
    } else {
        "the start of the search"
    };
    let _ = writeln!(
        md,
        "\n## Best layouts: where the patches go\n\n\
         For each scenario and objective, the layout design of `acld optimize` (particle swarm, then a \
         Nelder-Mead polish) over {counts_text}, each patch and gap at least {} of the beam, under the scenario's own \
         voltage limits. The cost is the band average over {POINTS} equally spaced frequencies from {} to {} Hz of the \
         sound power (min-power control) or the kinetic energy (min-KE control), as a level in dB (mean power or energy, \
         then dB). The search is deliberately short and repeatable: seed {SEED}, population {POPULATION}, at most \
         {GENERATIONS} generations and {POLISH} polish iterations; a longer run (`acld optimize --generations 60`) may \
         find better layouts. \"Own layout\" is the scenario's as it is ({own_text}); a negative change is an \
         improvement. `layouts.json` has every row.\n",
        acld_design::space::DEFAULT_MIN_SHARE,
        band_hz.0,
        band_hz.1
    );
    let _ = writeln!(
        md,
        "| scenario | objective | patches | best layout (xi) | cost (dB) | own layout (dB) | change (dB) | evaluations |\n|---|---|---|---|---|---|---|---|"
    );
    let mut json = Vec::new();
    for s in &ctx.subjects {
        let sc = s.layout.scenario();
        let own: Vec<(f64, f64)> = sc.patches.iter().map(|p| (p.start, p.end)).collect();
        if own.is_empty() {
            continue;
        }
        let coverage: f64 = own.iter().map(|(a, b)| b - a).sum();
        let counts: Vec<usize> = if ctx.reproduce {
            vec![1, 2]
        } else {
            vec![own.len()]
        };
        for objective in ["sound-power", "ke"] {
            let objective = Objective::parse(objective).map_err(|e| e.to_string())?;
            // The own layout as it is (its count, coverage and no minimum sizes).
            let reference = Design {
                scenario: sc.clone(),
                count: own.len(),
                coverage: Coverage::fixed(coverage),
                min_length: f64::MIN_POSITIVE,
                min_gap: 0.0,
                band_hz,
                points: POINTS,
                objective: objective.clone(),
            };
            let own_cost = reference.evaluate(&own).ok().map(|e| e.cost_db);
            for &count in &counts {
                let design = Design {
                    count,
                    min_length: acld_design::space::DEFAULT_MIN_SHARE,
                    min_gap: acld_design::space::DEFAULT_MIN_SHARE,
                    ..reference.clone()
                };
                let seeds: Vec<Vec<(f64, f64)>> = if design.check(&own).is_ok() {
                    vec![own.clone()]
                } else {
                    Vec::new()
                };
                let row = match design
                    .validate()
                    .and_then(|_| search(&design, &seeds, &options, &|| ()))
                {
                    Ok(r) => r,
                    Err(e) => {
                        let _ = writeln!(
                            md,
                            "| {} | {objective} | {count} | no layout: {e} | - | - | - | - |",
                            s.label
                        );
                        continue;
                    }
                };
                let layout = row
                    .best
                    .extents
                    .iter()
                    .map(|(a, b)| format!("{a:.3}-{b:.3}"))
                    .collect::<Vec<_>>()
                    .join(", ");
                let cell = |c: Option<f64>| c.map_or("-".to_string(), |c| format!("{c:.2}"));
                let own_text = own
                    .iter()
                    .map(|(a, b)| format!("{a}-{b}"))
                    .collect::<Vec<_>>()
                    .join(", ");
                let _ = writeln!(
                    md,
                    "| {} | {objective} | {count} | {layout} | {:.2} | {} (xi {own_text}) | {} | {} |",
                    s.label,
                    row.best.cost_db,
                    cell(own_cost),
                    cell(own_cost.map(|c| row.best.cost_db - c)),
                    row.evaluations
                );
                json.push(serde_json::json!({
                    "scenario": s.name,
                    "objective": objective.to_string(),
                    "unit": objective.unit(),
                    "patches": count,
                    "coverage": coverage,
                    "best_extents": row.best.extents,
                    "best_cost_db": row.best.cost_db,
                    "distinct": row.distinct.iter().map(|c| serde_json::json!({
                        "extents": c.extents, "cost_db": c.cost_db
                    })).collect::<Vec<_>>(),
                    "own_extents": own,
                    "own_cost_db": own_cost,
                    "evaluations": row.evaluations,
                    "generations": row.generations,
                    "band_hz": [band_hz.0, band_hz.1],
                    "points": POINTS,
                    "seed": SEED,
                    "population": POPULATION,
                    "max_generations": GENERATIONS,
                    "polish_iterations": POLISH,
                }));
            }
        }
    }
    md.push('\n');
    let text = serde_json::to_string_pretty(&json).map_err(|e| e.to_string())?;
    out.write("layouts.json", text.as_bytes())?;
    Ok(md)
}

/// Without the `design` feature: no section.
#[cfg(not(feature = "design"))]
pub fn section(_ctx: &Context, _out: &mut Out) -> Result<String, String> {
    Ok(String::new())
}
