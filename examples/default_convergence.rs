//! The error of cubic element counts (`order = 3`), against a converged
//! reference (320 uniform elements, cross-checked by 128/128 assumed modes), on the
//! paper's beams and layouts like them, at held-out frequencies of the default band
//! and up to 10 kHz: every number `acld eval` and `acld modes` print.
//!
//! `cargo run --release --example default_convergence [N ...]` (default N: 32 40 48 64)
//!
//! Prints, per quantity, the worst error of each N and where; relative for the loss
//! factors, voltages and frequencies, absolute dB for the kinetic energy and sound
//! power. Then the same per frequency band, to show where a higher frequency needs more.

use acld::core::layout::{Layout, Method, ModeCounts};
use acld::core::{scenarios, Model, Scenario};
use acld::evaluate::{Evaluator, EvaluatorOptions, PointResult};
use common::numbers;

mod common;

const REFERENCE_ELEMENTS: usize = 320;

/// Held-out frequencies (none on a grid any test or snapshot uses).
const FREQS: [f64; 14] = [
    7.3, 37.1, 113.7, 251.3, 433.9, 641.1, 877.7, 997.3, 1499.0, 2713.0, 4409.0, 6907.0, 8311.0,
    9901.0,
];

fn layouts() -> Vec<(String, Scenario)> {
    let mut out = Vec::new();
    for beam in ["paper-ss", "paper-clamped", "paper-cantilever"] {
        let s = scenarios::builtin(beam).unwrap();
        out.push((beam.to_string(), s.clone()));
        for ext in [
            vec![(0.05, 0.25)],
            vec![(0.43, 0.61)],
            vec![(0.1, 0.3), (0.55, 0.8)],
        ] {
            let label = ext
                .iter()
                .map(|(a, b)| format!("{a}-{b}"))
                .collect::<Vec<_>>()
                .join(",");
            out.push((
                format!("{beam} @{label}"),
                s.clone().with_patch_extents(&ext).unwrap(),
            ));
        }
    }
    out
}

fn with_elements(s: &Scenario, n: usize) -> Layout {
    let mut s = s.clone();
    s.discretization.method = Method::Elements;
    s.discretization.elements = n;
    // The cubic elements this study measured (README's table); the default order is 8.
    s.discretization.order = 3;
    Layout::new(s).unwrap()
}

fn with_modes(s: &Scenario, n: usize) -> Layout {
    let mut s = s.clone();
    s.discretization.method = Method::Modes;
    s.modes = ModeCounts {
        flexural: n,
        longitudinal: n,
    };
    Layout::new(s).unwrap()
}

fn modes(layout: &Layout) -> Vec<(&'static str, f64)> {
    let m = Model::new(layout).unwrap();
    let names_f = ["f1 natural", "f2 natural", "f3 natural", "f4 natural"];
    let names_d = ["f1 damped", "f2 damped", "f3 damped", "f4 damped"];
    let names_e = ["eta1 damped", "eta2 damped", "eta3 damped", "eta4 damped"];
    let mut out = Vec::new();
    if let Ok(nat) = m.natural_frequencies(4) {
        for (k, n) in nat.iter().enumerate() {
            out.push((names_f[k], n.freq_hz));
        }
    }
    if let Ok(d) = m.damped_modes(4) {
        for (k, n) in d.iter().enumerate() {
            out.push((names_d[k], n.freq_hz));
            out.push((names_e[k], n.loss_factor));
        }
    }
    out
}

fn err(a: f64, b: f64, db: bool) -> f64 {
    if db {
        (a - b).abs()
    } else {
        (a - b).abs() / b.abs().max(1e-300)
    }
}

fn point(layout: &Layout, f: f64) -> Option<PointResult> {
    Evaluator::new(layout, EvaluatorOptions::default())
        .ok()?
        .evaluate(f)
        .ok()
}

#[derive(Default, Clone)]
struct Worst {
    e: f64,
    at: String,
}

/// The host's bending wavelength (m) at `f` (Hz): `2 pi / k`, `k^4 = w^2 rho h / (E h^3 / 12)`.
fn bending_wavelength(s: &Scenario, f: f64) -> f64 {
    let b = &s.beam;
    let w = 2.0 * std::f64::consts::PI * f;
    let k = (w * w * b.density * 12.0 / (b.youngs_modulus * b.thickness * b.thickness)).powf(0.25);
    2.0 * std::f64::consts::PI / k
}

/// `--resolved`: per element count and frequency, the elements per bending wavelength
/// and the worst error over the layouts and quantities as a multiple of the target
/// (1e-4 relative, 0.002 dB); the reference is 480 elements.
fn resolved() {
    let ns = [16usize, 24, 32, 48, 64, 80, 96, 128, 160];
    let freqs: Vec<f64> = (0..=24)
        .map(|i| 97.0 * (10_300.0f64 / 97.0).powf(i as f64 / 24.0))
        .collect();
    println!("elements,freq_hz,elements_per_wavelength,worst_over_target,where");
    let layouts = layouts();
    for &f in &freqs {
        let refs: Vec<Option<PointResult>> = layouts
            .iter()
            .map(|(_, s)| point(&with_elements(s, 480), f))
            .collect();
        for &n in &ns {
            let (mut worst, mut at) = (0.0f64, String::new());
            let mut ppw = f64::INFINITY;
            for ((name, s), r) in layouts.iter().zip(&refs) {
                let Some(r) = r else { continue };
                ppw = ppw.min(bending_wavelength(s, f) * n as f64 / s.beam.length);
                let Some(p) = point(&with_elements(s, n), f) else {
                    continue;
                };
                for ((q, a, db), (_, b, _)) in numbers(&p).into_iter().zip(numbers(r)) {
                    let e = err(a, b, db) / if db { 0.002 } else { 1e-4 };
                    if e > worst {
                        worst = e;
                        at = format!("{name}: {q}");
                    }
                }
            }
            println!("{n},{f:.1},{ppw:.2},{worst:.3},{at}");
        }
    }
}

fn main() {
    if std::env::args().nth(1).as_deref() == Some("--resolved") {
        return resolved();
    }
    let ns: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("element counts"))
        .collect();
    let ns = if ns.is_empty() {
        vec![32, 40, 48, 64]
    } else {
        ns
    };
    // (quantity, n index, band) -> worst; bands: <= 1 kHz, <= 10 kHz.
    let mut worst: std::collections::BTreeMap<(&str, usize, usize), Worst> = Default::default();
    let mut keep = |q: &'static str, i: usize, band: usize, e: f64, at: String| {
        let w = worst.entry((q, i, band)).or_default();
        if e > w.e || e.is_nan() {
            *w = Worst { e, at };
        }
    };
    let mut cross = 0.0f64;
    for (name, s) in layouts() {
        let reference = with_elements(&s, REFERENCE_ELEMENTS);
        // Frequencies and modes.
        let mref = modes(&reference);
        for (i, &n) in ns.iter().enumerate() {
            for ((q, a), (_, b)) in modes(&with_elements(&s, n)).into_iter().zip(&mref) {
                keep(q, i, 0, err(a, *b, false), name.clone());
            }
        }
        for &f in &FREQS {
            let Some(r) = point(&reference, f) else {
                eprintln!("{name} {f} Hz: the reference has no answer");
                continue;
            };
            let rn = numbers(&r);
            // Cross-check of the reference on the one-patch paper beams.
            if !name.contains('@') && f <= 1000.0 {
                if let Some(m) = point(&with_modes(&s, 128), f) {
                    for ((q, a, db), (_, b, _)) in numbers(&m).into_iter().zip(&rn) {
                        if !q.starts_with("bare") {
                            cross = cross.max(err(a, *b, db) / if db { 20.0 } else { 1.0 });
                        }
                    }
                }
            }
            let band = usize::from(f > 1000.0);
            for (i, &n) in ns.iter().enumerate() {
                let Some(p) = point(&with_elements(&s, n), f) else {
                    keep("no answer", i, band, f64::NAN, format!("{name} {f} Hz"));
                    continue;
                };
                for ((q, a, db), (_, b, _)) in numbers(&p).into_iter().zip(&rn) {
                    keep(q, i, band, err(a, *b, db), format!("{name} {f} Hz"));
                }
            }
        }
    }
    println!(
        "reference: {REFERENCE_ELEMENTS} elements; against 128/128 assumed modes (one-patch paper beams, to 1 kHz): worst {cross:.1e} (relative; dB / 20)"
    );
    for (band, title) in [
        (0, "frequencies and modes, and the band to 1 kHz"),
        (1, "1 to 10 kHz"),
    ] {
        println!("\n## {title}\n");
        print!("| quantity |");
        for n in &ns {
            print!(" N = {n} |");
        }
        println!(" worst at (largest N) |");
        print!("| --- |");
        for _ in &ns {
            print!(" --- |");
        }
        println!(" --- |");
        let quantities: Vec<&str> = {
            let mut q: Vec<&str> = worst.keys().filter(|k| k.2 == band).map(|k| k.0).collect();
            q.dedup();
            q
        };
        for q in quantities {
            print!("| {q} |");
            let mut at = String::new();
            for i in 0..ns.len() {
                let w = worst.get(&(q, i, band)).cloned().unwrap_or_default();
                if q.contains("dB") {
                    print!(" {:.5} dB |", w.e);
                } else {
                    print!(" {:.1e} |", w.e);
                }
                at = w.at;
            }
            println!(" {at} |");
        }
    }
}
