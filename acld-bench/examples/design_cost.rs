//! Repeats one layout-design cost evaluation (or, with the term `sweep`/`sweep-sound`,
//! one plain sweep point at 500 Hz, 100 times per repeat) for a profiler or an
//! instruction count: the bench group `design`'s layouts (paper-ss; 1 patch 0.3-0.7
//! or 2 patches 0.1-0.3, 0.6-0.8; 50 V per patch; 100 band points, 20-1000 Hz).
//! Prints the time per cost and per point (a loaded machine's wall clock).
//!
//! `cargo run --release -p acld-bench --example design_cost -- modes|elements 1|2 ke|sound-power|loss-factor|sweep|sweep-sound REPEATS`
//!
//! Instructions per point, independent of the machine's load (the count of
//! `REPEATS` minus that of 0, over `100 REPEATS`):
//! `valgrind --tool=callgrind target/release/examples/design_cost modes 2 loss-factor 5`

use acld::design::{Coverage, Design, Objective, Term};
use acld::evaluate::{Evaluator, EvaluatorOptions};
use acld_core::layout::Method;
use acld_core::{scenarios, Layout};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let method = match args.get(1).map(String::as_str) {
        Some("elements") => Method::Elements,
        _ => Method::Modes,
    };
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(2);
    let what = args.get(3).map(String::as_str).unwrap_or("loss-factor");
    let term = match what {
        "ke" => Term::KineticEnergy,
        "sound-power" => Term::SoundPower,
        _ => Term::LossFactor,
    };
    let reps: usize = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(200);
    let extents = if n == 1 {
        vec![(0.3, 0.7)]
    } else {
        vec![(0.1, 0.3), (0.6, 0.8)]
    };
    let mut s = scenarios::builtin("paper-ss").expect("scenario");
    s.discretization.method = method;
    let s = s.with_patch_extents(&extents).expect("extents");
    if what.starts_with("sweep") {
        let ev = Evaluator::new(
            &Layout::new(s).expect("layout"),
            EvaluatorOptions {
                solver: None,
                sound_power: what == "sweep-sound",
            },
        )
        .expect("evaluator");
        let mut ws = ev.workspace();
        let t = std::time::Instant::now();
        for _ in 0..reps * 100 {
            std::hint::black_box(ev.evaluate_with(500.0, &mut ws).expect("point"));
        }
        let dt = t.elapsed().as_secs_f64() / (reps * 100).max(1) as f64;
        println!("{:.2} us per sweep point", dt * 1e6);
        return;
    }
    let d = Design {
        scenario: s.with_max_voltage(Some(50.0)),
        count: n,
        coverage: Coverage::fixed(0.4),
        min_length: 0.02,
        min_gap: 0.02,
        band_hz: (20.0, 1000.0),
        points: 100,
        objective: Objective::single(term),
    };
    d.validate().expect("design");
    let t = std::time::Instant::now();
    let mut c = 0.0;
    for _ in 0..reps {
        c += d.evaluate_sequential(&extents).expect("cost").cost_db;
    }
    let dt = t.elapsed().as_secs_f64() / reps as f64;
    println!(
        "{:.3} ms per cost ({:.2} us per point), cost {}",
        dt * 1e3,
        dt * 1e4,
        c / reps as f64
    );
}
