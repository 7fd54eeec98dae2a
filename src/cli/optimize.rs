//! `acld optimize`: the layout design of acld-design on the command line.
//!
//! Nothing is written unless the run succeeds, and an existing result at `--out`
//! whose layout lies in this design space is seeded into the search and only
//! replaced by a strictly better layout.

use super::args::ModelArgs;
use super::commands;
use acld::core::Scenario;
use acld::design::{self, Coverage, Design, Objective, SearchOptions, Term};
use clap::Args;
use std::path::{Path, PathBuf};

/// Arguments of `acld optimize`.
#[derive(Args, Debug)]
pub struct OptimizeArgs {
    /// The scenario (its layout is the start; --patches gives another start layout,
    /// --max-voltage one limit for every patch, --modes-* the mode counts).
    #[command(flatten)]
    pub model: ModelArgs,
    /// Patch count, 1 to 8 (default: the start layout's).
    #[arg(long, value_name = "N")]
    pub count: Option<usize>,
    /// Total covered share of the beam: SHARE (fixed) or MIN-MAX (free within the
    /// bounds). Default: the start layout's coverage, fixed.
    #[arg(long, value_name = "SHARE|MIN-MAX")]
    pub coverage: Option<String>,
    /// Smallest patch length (share of the beam).
    #[arg(long, value_name = "SHARE", default_value_t = design::space::DEFAULT_MIN_SHARE)]
    pub min_length: f64,
    /// Smallest gap between neighbouring patches (share of the beam).
    #[arg(long, value_name = "SHARE", default_value_t = design::space::DEFAULT_MIN_SHARE)]
    pub min_gap: f64,
    /// Band in Hz, "FROM-TO".
    #[arg(long, value_name = "FROM-TO", default_value = "20-1000")]
    pub band: String,
    /// sound-power (band-averaged, min-power control), ke (band-averaged, min-KE
    /// control), loss-factor (smallest maximum loss factor in the band; needs
    /// limits), or a weighted sum of their dB such as ke=1,sound-power=0.5.
    #[arg(long, default_value = "sound-power")]
    pub objective: String,
    /// Frequency points in the band (both ends included).
    #[arg(long, value_name = "N", default_value_t = 100)]
    pub points: usize,
    /// Seed of the search (the same seed gives the same run).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub seed: u64,
    /// Population of the particle swarm (0: 8 per dimension, 16 to 48).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub population: usize,
    /// Generations of the particle swarm at most.
    #[arg(long, value_name = "K", default_value_t = 60)]
    pub generations: usize,
    /// Nelder-Mead iterations of the final polish at most.
    #[arg(long, value_name = "K", default_value_t = 80)]
    pub iters: u64,
    /// Output scenario TOML (FILE.svg beside it: the objective before and after).
    #[arg(long, value_name = "FILE.toml")]
    pub out: PathBuf,
    /// Replace an existing result at --out even if it is as good.
    #[arg(long)]
    pub force: bool,
}

fn parse_pair(s: &str) -> Option<(f64, f64)> {
    let (a, b) = s.split_once('-')?;
    Some((a.trim().parse().ok()?, b.trim().parse().ok()?))
}

fn extents_text(e: &[(f64, f64)]) -> String {
    e.iter()
        .map(|(a, b)| format!("{a:.4}-{b:.4}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Runs `acld optimize`.
pub fn run(args: &OptimizeArgs) -> Result<(), String> {
    let objective = Objective::parse(&args.objective).map_err(|e| e.to_string())?;
    let start_layout = commands::layout(&args.model)?;
    // Every layout of the same beam and load would optimize numerical noise.
    acld::evaluate::check_load(&start_layout).map_err(|e| format!("{e}; nothing written"))?;
    let start = start_layout.scenario().clone();
    let start_extents: Vec<(f64, f64)> = start.patches.iter().map(|p| (p.start, p.end)).collect();
    if start_extents.is_empty() {
        return Err(
            "the scenario has no [[patch]] to take the layers from: add one, or give --patches"
                .into(),
        );
    }
    let count = args.count.unwrap_or(start_extents.len());
    let coverage = match &args.coverage {
        None => Coverage::fixed(start_extents.iter().map(|(a, b)| b - a).sum()),
        Some(s) => match (s.trim().parse::<f64>(), parse_pair(s)) {
            (Ok(c), _) => Coverage::fixed(c),
            (_, Some((a, b))) if a < b => Coverage { min: a, max: b },
            _ => {
                return Err(format!(
                    "invalid input: `--coverage` = {s}; allowed: a share in (0, 1) such as 0.4, or a range MIN-MAX such as 0.2-0.6"
                ))
            }
        },
    };
    let band_hz = parse_pair(&args.band).ok_or_else(|| {
        format!(
            "invalid input: `--band` = {}; allowed: FROM-TO in Hz with FROM < TO, e.g. 20-1000",
            args.band
        )
    })?;
    let design = Design {
        scenario: start.clone(),
        count,
        coverage,
        min_length: args.min_length,
        min_gap: args.min_gap,
        band_hz,
        points: args.points,
        objective: objective.clone(),
    };
    design.validate().map_err(|e| e.to_string())?;

    // The start: the scenario's layout where it lies in the design space.
    let mut seeds = Vec::new();
    let mut reference = design.clone();
    let start_cost = match design.check(&start_extents) {
        Ok(()) => {
            seeds.push(start_extents.clone());
            Some(design.evaluate(&start_extents))
        }
        Err(e) => {
            commands::note(&format!(
                "note: the start layout (xi {}) is not in the design space ({e}); the search starts from spread points, and its cost is the reference",
                extents_text(&start_extents)
            ));
            // The same cost of the start layout as it is (its own count and coverage).
            reference = Design {
                count: start_extents.len(),
                coverage: Coverage::fixed(start_extents.iter().map(|(a, b)| b - a).sum()),
                min_length: f64::MIN_POSITIVE,
                min_gap: 0.0,
                ..design.clone()
            };
            Some(reference.evaluate(&start_extents))
        }
    };
    let start_cost = match start_cost {
        Some(Ok(c)) => Some(c),
        Some(Err(e)) => {
            commands::note(&format!(
                "note: the start layout (xi {}) has no cost: {e}",
                extents_text(&start_extents)
            ));
            None
        }
        None => None,
    };
    // Only a regular file (or a missing path) gets the figure beside it and can
    // hold an earlier result; `-`, /dev/stdout, a device or a FIFO get the TOML alone.
    let file = match acld::output::destination(&args.out) {
        Ok(acld::output::Destination::Replace(p)) => Some(p),
        Ok(_) => None,
        Err(e) => return Err(format!("cannot write `--out` {}: {e}", args.out.display())),
    };
    if file.is_some() {
        super::commands::check_figure_beside("--out", &args.out, &args.out.with_extension("svg"))?;
    }
    // An earlier result at --out: seeded, and kept unless beaten.
    let earlier = file.as_deref().and_then(|p| existing_result(p, &design));
    if let Some((e, _)) = &earlier {
        seeds.push(e.clone());
    }

    let options = SearchOptions {
        seed: args.seed,
        population: args.population,
        generations: args.generations,
        polish_iterations: args.iters,
        ..SearchOptions::default()
    };
    let t0 = std::time::Instant::now();
    let pb = acld::report::progress_bar(0, true);
    pb.set_message("cost evaluations");
    let res = design::search(&design, &seeds, &options, &|| pb.inc(1));
    pb.finish_and_clear();
    let res = res.map_err(|e| format!("{e}; nothing written"))?;
    design
        .check(&res.best.extents)
        .map_err(|e| format!("internal: the best layout is infeasible ({e}); nothing written"))?;
    let unit = objective.unit();
    let a_text = start_cost
        .as_ref()
        .map_or("(no start in the design space)".to_string(), |c| {
            format!("{:.4}", c.cost_db)
        });
    eprintln!(
        "{} of {} ({}, seed {}, {:.2} s)",
        super::commands::plural(res.evaluations, "cost evaluation"),
        super::commands::plural(design.points, "point"),
        super::commands::plural(res.generations, "generation"),
        args.seed,
        t0.elapsed().as_secs_f64()
    );
    eprintln!("cost {a_text} -> {:.4} {unit}", res.best.cost_db);
    eprintln!("best distinct layouts (xi):");
    for (i, c) in res.distinct.iter().enumerate() {
        eprintln!(
            "  {}. {}  cost {:.4} {unit}",
            i + 1,
            extents_text(&c.extents),
            c.cost_db
        );
    }
    if res.failures.0 > 0 {
        commands::note(&format!(
            "note: {} of the evaluations had no cost (last: {})",
            res.failures.0,
            res.failures.1.as_deref().unwrap_or("?")
        ));
    }
    if let Some((e, c)) = &earlier {
        if res.best.cost_db >= c - 1e-9 && !args.force {
            eprintln!(
                "kept {}: its layout (xi {}, cost {c:.4} {unit}) is as good as any found; nothing written (--force replaces it)",
                args.out.display(),
                extents_text(e)
            );
            return Ok(());
        }
    }

    // Everything rendered before anything is written.
    let best_eval = design
        .evaluate(&res.best.extents)
        .map_err(|e| format!("{e}; nothing written"))?;
    let mut sc = design.scenario_at(&res.best.extents);
    let limits = match design.limits() {
        None => "none".to_string(),
        Some(l) => l
            .iter()
            .map(|v| {
                if v.is_finite() {
                    format!("{v} V")
                } else {
                    "none".into()
                }
            })
            .collect::<Vec<_>>()
            .join(", "),
    };
    let cov: f64 = res.best.extents.iter().map(|(a, b)| b - a).sum();
    sc.description = format!(
        "Layout by `acld optimize` from `{}`: {} at xi {} (coverage {cov:.4}); objective {objective} over {}-{} Hz ({} points), voltage limits {limits}; cost {a_text} -> {:.4} {unit} (seed {})",
        args.model.scenario,
        super::commands::plural(count, "patch"),
        extents_text(&res.best.extents),
        band_hz.0,
        band_hz.1,
        design.points,
        best_eval.cost_db,
        args.seed
    );
    let text = sc.to_toml_string().map_err(|e| e.to_string())?;
    let start_fig = start_cost
        .is_some()
        .then_some((&reference, &start_extents[..]));
    let svg = figure(&design, start_fig, &res.best.extents)?;
    let Some(target) = file else {
        write(&args.out, &text)?;
        eprintln!(
            "wrote the scenario to {} (no figure: --out is not a regular file)",
            if args.out.as_os_str() == "-" {
                "standard output".to_string()
            } else {
                args.out.display().to_string()
            }
        );
        return Ok(());
    };
    let svg_path = args.out.with_extension("svg");
    if let Some(dir) = target.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    super::commands::write_both("--out", (&args.out, &text), (&svg_path, &svg))?;
    eprintln!("wrote {} and {}", args.out.display(), svg_path.display());
    Ok(())
}

fn write(path: &Path, text: &str) -> Result<(), String> {
    acld::sweep::write_atomic(path, text.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// The layout and cost of an earlier result at `out`, if it is a scenario whose
/// layout lies in this design space and has a cost.
fn existing_result(out: &Path, design: &Design) -> Option<(Vec<(f64, f64)>, f64)> {
    let text = std::fs::read_to_string(out).ok()?;
    let s = Scenario::from_toml_str(&text).ok()?;
    let e: Vec<(f64, f64)> = s.patches.iter().map(|p| (p.start, p.end)).collect();
    design.check(&e).ok()?;
    let c = design.evaluate(&e).ok()?.cost_db;
    Some((e, c))
}

/// The first term's spectrum, start against best.
fn figure(
    design: &Design,
    start: Option<(&Design, &[(f64, f64)])>,
    best: &[(f64, f64)],
) -> Result<String, String> {
    let (term, _) = design.objective.terms[0];
    let (ylabel, db) = match term {
        Term::SoundPower => ("Sound power, min-power control (dB re 1e-12 W)", true),
        Term::KineticEnergy => ("Kinetic energy, min-KE control (dB re 1e-12 J)", true),
        Term::LossFactor => ("Maximum loss factor under the limits (-)", false),
    };
    let conv = |x: f64| if db { 10.0 * (x / 1e-12).log10() } else { x };
    let (a, b) = design.band_hz;
    let mut fig = acld::plots::Figure::new(
        &format!(
            "Layout design ({}, {a}-{b} Hz): start against best",
            design.objective
        ),
        acld::plots::FREQ,
        ylabel,
        acld::plots::YScale::Linear,
    );
    let mut lines = vec![(
        "best",
        design,
        best,
        acld::plots::colors::MAX,
        acld::plots::Dash::Solid,
    )];
    if let Some((d, s)) = start {
        lines.insert(
            0,
            (
                "start",
                d,
                s,
                acld::plots::colors::PASSIVE,
                acld::plots::Dash::Dashed,
            ),
        );
    }
    for (label, d, ext, color, dash) in lines {
        let sp = d.spectrum(ext).map_err(|e| e.to_string())?;
        fig.lines.push(acld::plots::Line {
            label: format!("{label}: xi {}", extents_text(ext)),
            points: sp
                .freqs_hz
                .iter()
                .zip(&sp.values)
                .map(|(&f, v)| (f, Some(conv(v[0])).filter(|y| y.is_finite())))
                .collect(),
            color,
            dash,
            width: 2,
        });
    }
    acld::plots::render(&fig)
}
