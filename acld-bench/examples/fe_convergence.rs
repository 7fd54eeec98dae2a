//! Accuracy of the element discretizations against a converged reference, through
//! the evaluator (what `acld eval` prints): the worst error over 1 Hz - 10 kHz (log
//! grid) and the default band (1 - 1000 Hz, 0.5 Hz) on paper-ss, paper-clamped and
//! paper-cantilever. Usage:
//! `cargo run --release -p acld-bench --example fe_convergence -- [--sound] REF SPEC...`
//! with SPEC `N` (elements per beam length) or `N:ORDER` (element order 3 to 8).
//! The last column is the lowest frequency where any quantity misses the target.
use acld::evaluate::{Evaluator, EvaluatorOptions, PointResult};
use acld_bench::scenario;
use acld_core::layout::Method;
use acld_core::{Layout, Scenario};

fn spec(base: &Scenario, s: &str) -> Scenario {
    let mut sc = base.clone();
    sc.discretization.method = Method::Elements;
    let mut parts = s.split(':');
    sc.discretization.elements = parts.next().unwrap().parse().unwrap();
    if let Some(o) = parts.next() {
        sc.discretization.order = o.parse().unwrap();
    }
    sc
}

/// passive eta, max eta, |V| max, |V| paper, KE passive dB, KE max dB, KE paper dB, bare KE dB, SP passive dB, SP max dB.
fn values(r: &PointResult) -> [f64; 10] {
    let s = &r.strategies;
    let p = s.passive();
    let m = s.max().and_then(|o| o.as_ref()).expect("max");
    let pr = s.paper().and_then(|o| o.as_ref()).expect("paper");
    [
        p.loss_factor,
        m.loss_factor,
        m.voltages[0].abs,
        pr.voltages[0].abs,
        p.kinetic_energy_db,
        m.kinetic_energy_db,
        pr.kinetic_energy_db,
        r.bare.kinetic_energy_db,
        p.sound_power_db.unwrap_or(0.0),
        m.sound_power_db.unwrap_or(0.0),
    ]
}

const NAMES: [&str; 10] = [
    "eta_pas",
    "eta_max",
    "|V|max",
    "|V|paper",
    "KEpas_dB",
    "KEmax_dB",
    "KEpap_dB",
    "KEbare_dB",
    "SPpas_dB",
    "SPmax_dB",
];

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let sound = args.first().is_some_and(|a| a == "--sound");
    if sound {
        args.remove(0);
    }
    let reference = args.remove(0);
    let mut freqs: Vec<f64> = (0..=240)
        .map(|j| 10f64.powf(4.0 * j as f64 / 240.0))
        .collect();
    if !sound {
        freqs.extend((2..2000).map(|j| 0.5 * j as f64));
    }
    let opts = || EvaluatorOptions {
        solver: None,
        sound_power: sound,
    };
    let cols = if sound { 10 } else { 8 };
    println!(
        "worst error over {} frequencies; loss factors and |V| relative, levels in dB",
        freqs.len()
    );
    println!("| beam | spec | n_dof | {} |", NAMES[..cols].join(" | "));
    for name in ["paper-ss", "paper-clamped", "paper-cantilever"] {
        let base = scenario(name, 12, 12);
        let rs = spec(&base, &reference);
        let ev = Evaluator::new(&Layout::new(rs).unwrap(), opts()).unwrap();
        let mut ws = ev.workspace();
        let refs: Vec<[f64; 10]> = freqs
            .iter()
            .map(|&f| values(&ev.evaluate_with(f, &mut ws).unwrap()))
            .collect();
        for sp in &args {
            let s = spec(&base, sp);
            let ev = Evaluator::new(&Layout::new(s).unwrap(), opts()).unwrap();
            let mut ws = ev.workspace();
            let mut worst = [(0.0f64, 0.0f64); 10];
            // The lowest frequency where any quantity misses 1e-4 / 0.002 dB.
            let mut first_miss: Option<f64> = None;
            for (f, r) in freqs.iter().zip(&refs) {
                let v = values(&ev.evaluate_with(*f, &mut ws).unwrap());
                for c in 0..cols {
                    let e = if c < 4 {
                        (v[c] - r[c]).abs() / r[c].abs()
                    } else {
                        (v[c] - r[c]).abs()
                    };
                    let target = if c < 4 { 1e-4 } else { 0.002 };
                    if e > target && first_miss.is_none_or(|m| *f < m) {
                        first_miss = Some(*f);
                    }
                    if e > worst[c].0 {
                        worst[c] = (e, *f);
                    }
                }
            }
            let cells: Vec<String> = worst[..cols]
                .iter()
                .map(|(e, f)| format!("{e:.1e} @{f:.0}"))
                .collect();
            println!(
                "| {name} | {sp} | {} | {} | first miss {} |",
                ev.model().elements().unwrap().n_dof(),
                cells.join(" | "),
                first_miss.map_or("none".to_string(), |f| format!("{f:.0} Hz"))
            );
        }
    }
}
