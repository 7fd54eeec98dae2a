//! Independent audit of issue 15's goal for the defaults (elements of order 8,
//! the count following the frequency: `resolution::elements_at`, 10 per beam
//! length at the top): every number `acld eval` and `acld modes` print, on the
//! paper's beams and layouts like them (other positions and lengths, two patches,
//! short patches near an end, a 1 cm patch), both kinematics, at held-out
//! frequencies from 1 Hz to 10 kHz, against 40 elements of order 8; that reference
//! is cross-checked against 80 of order 8 and against cubic elements (320, and
//! their Richardson extrapolation from 160/320, an independent basis of degree 3).
//! Then the per-point error estimate (`estimated_error`) against the true error,
//! and the frequency where the default stops meeting the target on each paper beam
//! beside where the resolution warning starts.
//!
//! `--counts`: which count of order 8 meets the goal up to which frequency.
//!
//! `cargo run --release --example audit_defaults [--quick] [--counts]`

use acld::core::layout::{Kinematics, Layout, Method};
use acld::core::{scenarios, Model, Scenario};
use acld::evaluate::{basis_limit, Evaluator, EvaluatorOptions, PointResult};
use common::numbers;
use estimate::{pinned, rel_v, BEAMS, EXTENTS};
use goal::{worst_over_target, TARGET_DB, TARGET_RELATIVE};
use std::collections::BTreeMap;

mod common;
#[allow(dead_code)] // the tests' part: estimate_and_truth, evaluator
#[path = "common/estimate.rs"]
mod estimate;
#[path = "common/goal.rs"]
mod goal;

fn layouts(quick: bool) -> Vec<(String, Scenario)> {
    // The bare beam, then the layouts the estimate's tests take.
    let extents = std::iter::once(&[][..]).chain(EXTENTS);
    let mut out = Vec::new();
    for beam in BEAMS {
        let s = scenarios::builtin(beam).unwrap();
        for ext in extents.clone() {
            if quick && ext.len() == 1 && ext[0].0 > 0.1 && ext[0].0 < 0.9 {
                continue;
            }
            let label = if ext.is_empty() {
                String::new()
            } else {
                format!(
                    " @{}",
                    ext.iter()
                        .map(|(a, b)| format!("{a}-{b:.3}"))
                        .collect::<Vec<_>>()
                        .join(",")
                )
            };
            let base = if ext.is_empty() {
                s.clone()
            } else {
                s.clone().with_patch_extents(ext).unwrap()
            };
            for k in Kinematics::ALL {
                let mut sc = base.clone();
                sc.beam.kinematics = k;
                out.push((format!("{beam}{label} {k}"), sc));
            }
        }
    }
    out
}

fn elements(s: &Scenario, n: usize, order: usize) -> Layout {
    Layout::new(pinned(s, n, order)).unwrap()
}

fn err(a: f64, b: f64, db: bool) -> f64 {
    if db {
        (a - b).abs()
    } else {
        (a - b).abs() / b.abs().max(1e-300)
    }
}

fn target(db: bool) -> f64 {
    if db {
        TARGET_DB
    } else {
        TARGET_RELATIVE
    }
}

fn point(layout: &Layout, f: f64, estimate: bool) -> Option<PointResult> {
    let ev = Evaluator::new(layout, EvaluatorOptions::default()).ok()?;
    let ev = if estimate {
        ev.with_estimate().ok()?
    } else {
        ev
    };
    ev.evaluate(f).ok()
}

fn modes(layout: &Layout) -> Vec<(&'static str, f64)> {
    let m = Model::new(layout).unwrap();
    let sd = layout.scenario().discretization;
    let nf = ["f1", "f2", "f3", "f4"];
    let df = ["damped f1", "damped f2", "damped f3", "damped f4"];
    let de = ["damped eta1", "damped eta2", "damped eta3", "damped eta4"];
    let mut out = Vec::new();
    let failed = |what: &str, e: &dyn std::fmt::Display| {
        println!(
            "{what} of {} ({}:{} {}): {e}",
            layout.scenario().name,
            sd.elements,
            sd.order,
            layout.scenario().beam.kinematics
        )
    };
    let natural = match m.natural_frequencies(4) {
        Ok(n) => n,
        Err(e) => {
            failed("natural frequencies", &e);
            return nf
                .iter()
                .chain(&df)
                .chain(&de)
                .map(|q| (*q, f64::NAN))
                .collect();
        }
    };
    for (k, n) in natural.iter().enumerate() {
        out.push((nf[k], n.freq_hz));
    }
    let damped = match m.damped_modes(4) {
        Ok(d) => d,
        Err(e) => {
            failed("damped modes", &e);
            // Keep the zip aligned: NaN marks the failure.
            return out
                .into_iter()
                .chain(df.iter().chain(&de).map(|q| (*q, f64::NAN)))
                .collect();
        }
    };
    for (k, n) in damped.iter().enumerate() {
        out.push((df[k], n.freq_hz));
        out.push((de[k], n.loss_factor));
    }
    out
}

#[derive(Default)]
struct Worst {
    e: f64,
    at: String,
}

fn keep(map: &mut BTreeMap<String, Worst>, q: &str, e: f64, at: String) {
    let w = map.entry(q.to_string()).or_default();
    if e > w.e || e.is_nan() {
        *w = Worst { e, at };
    }
}

/// `--counts`: which element count of order 8 meets the goal at which
/// frequency, over every layout, against 40 of order 8: per count, the first
/// frequency (of a dense held-out grid) where any layout reaches half the target
/// and the target, as a fraction of what the resolution rule
/// (`elements_resolve_hz`) says the count resolves.
fn counts(quick: bool) {
    let nf = if quick { 60 } else { 240 };
    let freqs: Vec<f64> = (0..nf)
        .map(|i| 1.07 * (10_990.0f64 / 1.07).powf(i as f64 / (nf - 1) as f64))
        .collect();
    let ns: Vec<usize> = (1..=10).collect();
    // worst[n][f]: (worst / target over layouts, where).
    let mut worst = vec![vec![(0.0f64, String::new()); nf]; ns.len()];
    let opts = || EvaluatorOptions {
        solver: None,
        sound_power: true,
    };
    for (name, s) in layouts(quick) {
        if s.patches.is_empty() {
            continue;
        }
        let Ok(r) = Evaluator::new(&elements(&s, 40, 8), opts()) else {
            continue;
        };
        let refs: Vec<Option<PointResult>> = freqs.iter().map(|&f| r.evaluate(f).ok()).collect();
        for (k, &n) in ns.iter().enumerate() {
            let ev = Evaluator::new(&elements(&s, n, 8), opts()).unwrap();
            let limit = acld::core::resolution::elements_resolve_hz(&s.beam, n, 8);
            for (j, &f) in freqs.iter().enumerate() {
                let Some(rp) = &refs[j] else { continue };
                let e = match ev.evaluate(f) {
                    Ok(p) => worst_over_target(&numbers(&p), &numbers(rp)),
                    Err(_) => (f64::INFINITY, "no answer"),
                };
                if e.0 > worst[k][j].0 {
                    worst[k][j] = (e.0, format!("{name} ({}, f/limit {:.2})", e.1, f / limit));
                }
            }
        }
    }
    println!("## first miss of n elements of order 8 against 40 of order 8, over every layout\n");
    println!("| n | limit (paper-ss, Hz) | first > 0.5 target (Hz, f/limit) | first > target (Hz, f/limit, where) | worst / target below the rule's limit |");
    println!("| --- | --- | --- | --- | --- |");
    let beam = scenarios::builtin("paper-ss").unwrap().beam;
    for (k, &n) in ns.iter().enumerate() {
        let limit = acld::core::resolution::elements_resolve_hz(&beam, n, 8);
        let first = |t: f64| {
            (0..nf)
                .find(|&j| worst[k][j].0 > t)
                .map(|j| format!("{:.0} ({})", freqs[j], worst[k][j].1))
                .unwrap_or_else(|| "none".into())
        };
        let below = (0..nf)
            .filter(|&j| freqs[j] <= limit)
            .map(|j| (worst[k][j].0, j))
            .fold((0.0, 0), |a, b| if b.0 > a.0 { b } else { a });
        println!(
            "| {n} | {limit:.0} | {} | {} | {:.2} at {:.0} Hz ({}) |",
            first(0.5),
            first(1.0),
            below.0,
            freqs[below.1],
            worst[k][below.1].1
        );
    }
}

/// Best time of one call (us): short batches, best of many (a loaded machine
/// leaves some batch uninterrupted).
fn time_us<F: FnMut()>(mut f: F) -> f64 {
    let t = std::time::Instant::now();
    f();
    let once = t.elapsed().as_secs_f64();
    let reps = ((2e-4 / once.max(1e-9)) as usize).clamp(1, 2000);
    let mut best = f64::INFINITY;
    for _ in 0..300 {
        let t = std::time::Instant::now();
        for _ in 0..reps {
            f();
        }
        best = best.min(t.elapsed().as_secs_f64() / reps as f64);
    }
    best * 1e6
}

/// `--cost`: a default point (one patch, no sound power) on paper-ss at the
/// paper's frequencies and above, against the same point at 10 elements
/// (`--elements 10`) and the 12/12 modes, as ratios of the same run.
fn cost() {
    let base = scenarios::builtin("paper-ss").unwrap();
    let opts = || EvaluatorOptions {
        solver: None,
        sound_power: false,
    };
    let mut fixed = base.clone();
    fixed.discretization.follow_frequency = false;
    let mut modes = base.clone();
    modes.discretization.method = Method::Modes;
    let ev = |s: &Scenario| Evaluator::new(&Layout::new(s.clone()).unwrap(), opts()).unwrap();
    let (d, x, m) = (ev(&base), ev(&fixed), ev(&modes));
    println!("| f (Hz) | elements used | default (us) | 10 elements (us) | modes 12/12 (us) | 10 / default | default / modes |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    for f in [61.7, 250.0, 640.0, 989.1, 2000.0, 5000.0, 9973.0] {
        let t = |e: &Evaluator| {
            let mut ws = e.workspace();
            time_us(|| {
                std::hint::black_box(e.evaluate_with(std::hint::black_box(f), &mut ws).unwrap());
            })
        };
        let (td, tx, tm) = (t(&d), t(&x), t(&m));
        println!(
            "| {f} | {} | {td:.2} | {tx:.2} | {tm:.2} | {:.2} | {:.2} |",
            d.elements_at(f),
            tx / td,
            td / tm
        );
    }
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    if std::env::args().any(|a| a == "--cost") {
        cost();
        return;
    }
    if std::env::args().any(|a| a == "--counts") {
        counts(quick);
        return;
    }
    let nf = if quick { 12 } else { 31 };
    // Held-out frequencies, log-spaced 1.07 Hz to 9973 Hz (none on a round grid).
    let freqs: Vec<f64> = (0..nf)
        .map(|i| 1.07 * (9973.0f64 / 1.07).powf(i as f64 / (nf - 1) as f64))
        .collect();
    let mut worst: BTreeMap<String, Worst> = BTreeMap::new();
    let mut cross: BTreeMap<String, Worst> = BTreeMap::new();
    // Estimate honesty per quantity: (min ratio, max ratio, points, silent misses).
    let mut honesty: BTreeMap<&str, (f64, f64, usize, usize, String)> = BTreeMap::new();
    let mut no_answer = Vec::new();
    for (name, s) in layouts(quick) {
        let d = Layout::new(s.clone()).unwrap();
        assert_eq!(
            (
                d.scenario().discretization.method,
                d.scenario().discretization.elements
            ),
            (Method::Elements, 10)
        );
        let r40 = elements(&s, 40, 8);
        let r80 = elements(&s, 80, 8);
        let (c160, c320) = (elements(&s, 160, 3), elements(&s, 320, 3));
        let mr = modes(&r40);
        for ((q, a), (_, b)) in modes(&d).into_iter().zip(&mr) {
            keep(&mut worst, q, err(a, *b, false) / 1e-4, name.clone());
        }
        for ((q, a), (_, b)) in modes(&r80).into_iter().zip(&mr) {
            keep(
                &mut cross,
                &format!("{q} (80:8)"),
                err(a, *b, false),
                name.clone(),
            );
        }
        for ((q, a), (_, b)) in modes(&c320).into_iter().zip(&mr) {
            keep(
                &mut cross,
                &format!("{q} (320:3)"),
                err(a, *b, false),
                name.clone(),
            );
        }
        for &f in &freqs {
            let at = format!("{name} {f:.1} Hz");
            let (Some(p), Some(r)) = (point(&d, f, true), point(&r40, f, false)) else {
                no_answer.push(at);
                continue;
            };
            let rn = numbers(&r);
            for ((q, a, db), (_, b, _)) in numbers(&p).into_iter().zip(&rn) {
                keep(&mut worst, q, err(a, *b, db) / target(db), at.clone());
            }
            // The reference's own error.
            let p80 = point(&r80, f, false);
            if let Some(p80) = &p80 {
                for ((q, a, db), (_, b, _)) in numbers(p80).into_iter().zip(&rn) {
                    keep(
                        &mut cross,
                        &format!("{q} (80:8)"),
                        err(a, *b, db),
                        at.clone(),
                    );
                }
            }
            if let (Some(a), Some(b)) = (point(&c160, f, false), point(&c320, f, false)) {
                for (((q, x1, db), (_, x2, _)), (_, y, _)) in
                    numbers(&a).into_iter().zip(numbers(&b)).zip(&rn)
                {
                    keep(
                        &mut cross,
                        &format!("{q} (320:3)"),
                        err(x2, *y, db),
                        at.clone(),
                    );
                    let rich = x2 + (x2 - x1) / 15.0;
                    keep(
                        &mut cross,
                        &format!("{q} (160/320:3 extrapolated)"),
                        err(rich, *y, db),
                        at.clone(),
                    );
                }
            }
            // Honesty of the estimate.
            let Some(e) = &p.estimate else {
                no_answer.push(format!("{at}: no estimate"));
                continue;
            };
            let pm = p.max().unwrap();
            let rm = r.max().unwrap();
            let noise = |q: &str| -> f64 {
                let Some(p80) = &p80 else {
                    return f64::INFINITY;
                };
                let (a, b) = (p80.max().unwrap(), rm);
                match q {
                    "passive loss factor" => err(
                        p80.strategies.passive().loss_factor,
                        r.strategies.passive().loss_factor,
                        false,
                    ),
                    "max loss factor" => err(a.loss_factor, b.loss_factor, false),
                    _ => rel_v(&a.voltages, &b.voltages),
                }
            };
            for (q, est, truth) in [
                (
                    "passive loss factor",
                    e.passive_loss_factor,
                    err(
                        p.strategies.passive().loss_factor,
                        r.strategies.passive().loss_factor,
                        false,
                    ),
                ),
                (
                    "max loss factor",
                    e.max_loss_factor.unwrap_or(f64::NAN),
                    err(pm.loss_factor, rm.loss_factor, false),
                ),
                (
                    "max voltages",
                    e.max_voltages.unwrap_or(f64::NAN),
                    rel_v(&pm.voltages, &rm.voltages),
                ),
            ] {
                let h = honesty
                    .entry(q)
                    .or_insert((f64::INFINITY, 0.0, 0, 0, String::new()));
                // Only where the truth is known: well above the reference's
                // own error (40 against 80 elements of order 8) and rounding.
                let n = noise(q);
                if truth > 1e-10 && truth > 10.0 * n {
                    let ratio = est / truth;
                    if ratio < h.0 {
                        h.0 = ratio;
                        h.4 = format!("{at} (est {est:.1e}, true {truth:.1e})");
                    }
                    h.1 = f64::max(h.1, ratio);
                    h.2 += 1;
                    if truth > est {
                        h.3 += 1;
                    }
                } else if truth > est && truth > 1e-8 {
                    println!("unverified: {q} at {at}: est {est:.1e}, true {truth:.1e}, reference noise {n:.1e}");
                }
            }
        }
    }
    println!("## default (order 8, the count following the frequency) against 40 of order 8, worst / target\n");
    println!("| quantity | worst / target | where |\n| --- | --- | --- |");
    for (q, w) in &worst {
        println!("| {q} | {:.2e} | {} |", w.e, w.at);
    }
    println!("\n## the reference's own error (relative, or dB)\n");
    println!("| quantity | worst | where |\n| --- | --- | --- |");
    for (q, w) in &cross {
        println!("| {q} | {:.1e} | {} |", w.e, w.at);
    }
    println!(
        "\n## estimated_error / true error (true > 1e-10 and > 10x the reference's own error)\n"
    );
    println!("| quantity | min ratio | max ratio | points | est < true | min at |");
    println!("| --- | --- | --- | --- | --- | --- |");
    for (q, h) in &honesty {
        println!(
            "| {q} | {:.2} | {:.2e} | {} | {} | {} |",
            h.0, h.1, h.2, h.3, h.4
        );
    }
    if !no_answer.is_empty() {
        println!("\nno answer: {no_answer:?}");
    }
    // Where the default stops meeting the target on each paper beam (both
    // kinematics), beside the warning's frequency.
    println!("\n## resolution: first miss of the default against 40:8, and the warning\n");
    for (name, s) in layouts(quick) {
        {
            let d = Layout::new(s.clone()).unwrap();
            let r = elements(&s, 40, 8);
            let warn = basis_limit(&d).freq_hz;
            let mut first = None;
            let mut f = 5000.0f64;
            while f < 40_000.0 {
                if let (Some(p), Some(q)) = (point(&d, f, false), point(&r, f, false)) {
                    let w = numbers(&p)
                        .into_iter()
                        .zip(numbers(&q))
                        .map(|((_, a, db), (_, b, _))| err(a, b, db) / target(db))
                        .fold(0.0, f64::max);
                    if w > 1.0 {
                        let q = numbers(&p)
                            .into_iter()
                            .zip(numbers(&q))
                            .find(|((_, a, db), (_, b, _))| err(*a, *b, *db) / target(*db) > 1.0)
                            .map(|x| x.0 .0)
                            .unwrap();
                        first = Some((f.round(), (w * 100.0).round() / 100.0, q));
                        break;
                    }
                }
                f *= 1.01;
            }
            println!("{name}: first miss {first:?}; warning above {warn:.0} Hz");
        }
    }
}
