//! How the cost grows (group `scaling`):
//! - `modes/N`: one core point (respond + eigen + loss factors + KE) of paper-ss with
//!   N5 = N3 = N, N = 6 .. 48; `modes-sound/N` adds prepare + two sound powers;
//! - `patches-respond/P`, `patches-eigen/P`, `patches-newton/P`, `patches-dual/P`
//!   (limit active), `patches-clarabel/P`: P = 1 .. 8 patches spread along the beam,
//!   N5 = N3 = 12. Without the `sdp` feature `clarabel` takes one patch only; the
//!   limited multi-patch problems are then benchmarked with `dual` alone;
//! - `points/n`: a serial sweep of n frequency points (1-1000 Hz, no sound power).
//!
//! Baselines (group `baseline`): `scaling-modes/N`, `scaling-patches-respond/P`.

mod common;

use acld::evaluate::{Evaluator, EvaluatorOptions};
use acld_bench::{
    frequencies, layout, limited, model, omega, problems, resonance_hz, scenario, with_patches,
};
use acld_core::control::{SolverWorkspace, VoltageSolver};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::hint::black_box;

/// Reports (once, on stderr) a backend that fails on a benchmarked problem; its
/// time to failure is still measured.
fn check(name: &str, patches: usize, r: Result<acld_core::ControlSolution, acld_core::SolveError>) {
    if let Err(e) = r {
        eprintln!("note: {name} fails on {patches} patch(es): {e}");
    }
}

const MODES: [usize; 5] = [6, 12, 24, 36, 48];
const PATCHES: [usize; 4] = [1, 2, 4, 8];
const POINTS: [usize; 4] = [250, 500, 1000, 2000];

fn scaling(c: &mut Criterion) {
    let eigen = acld_direct::EigenMaximizer::new();
    let mut g = c.benchmark_group("scaling");
    let mut bases = Vec::new();
    for n in MODES {
        let m = model(scenario("paper-ss", n, n));
        let w = omega(resonance_hz(&m));
        let mut core = common::CorePoint::new(&m);
        for sound in [false, true] {
            let id = if sound { "modes-sound" } else { "modes" };
            g.bench_function(BenchmarkId::new(id, n), |b| {
                b.iter(|| core.run(black_box(w), sound))
            });
        }
        bases.push((n, w, common::Baseline::new(&m)));
    }

    let newton = acld_iterative::Newton::default();
    let dual = acld_multi::Dual::new(Default::default());
    let clarabel = acld_multi::Clarabel::default();
    let mut pbases = Vec::new();
    for np in PATCHES {
        let m = model(with_patches(scenario("paper-ss", 12, 12), np));
        let p = problems(&m);
        let w = omega(p.freq_hz);
        let mut ws = m.workspace();
        g.bench_function(BenchmarkId::new("patches-respond", np), |b| {
            b.iter(|| m.respond(black_box(w), &mut ws).expect("respond"))
        });
        let mut sws = SolverWorkspace::new();
        check("eigen", np, eigen.solve(&p.pencil, &p.free, &mut sws));
        g.bench_with_input(BenchmarkId::new("patches-eigen", np), &p.pencil, |b, pr| {
            b.iter(|| eigen.solve(black_box(pr), &p.free, &mut sws))
        });
        check("newton", np, newton.solve(&p.pencil, &p.free, &mut sws));
        g.bench_with_input(
            BenchmarkId::new("patches-newton", np),
            &p.pencil,
            |b, pr| b.iter(|| newton.solve(black_box(pr), &p.free, &mut sws)),
        );
        let active = limited(&p.pencil, 0.5);
        check("dual", np, dual.solve(&p.pencil, &active, &mut sws));
        g.bench_with_input(BenchmarkId::new("patches-dual", np), &p.pencil, |b, pr| {
            b.iter(|| dual.solve(black_box(pr), &active, &mut sws))
        });
        if np == 1 || cfg!(feature = "sdp") {
            check("clarabel", np, clarabel.solve(&p.pencil, &active, &mut sws));
            g.bench_with_input(
                BenchmarkId::new("patches-clarabel", np),
                &p.pencil,
                |b, pr| b.iter(|| clarabel.solve(black_box(pr), &active, &mut sws)),
            );
        }
        pbases.push((np, w, common::Baseline::new(&m)));
    }

    let ev = Evaluator::new(
        &layout(scenario("paper-ss", 12, 12)),
        EvaluatorOptions {
            solver: None,
            sound_power: false,
        },
    )
    .expect("evaluator");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    g.sample_size(10);
    for n in POINTS {
        let freqs = frequencies(n, 1.0, 1000.0);
        g.bench_function(BenchmarkId::new("points", n), |b| {
            b.iter(|| pool.install(|| acld::sweep::run(&ev, black_box(&freqs))))
        });
    }
    g.finish();

    let mut g = c.benchmark_group("baseline");
    for (n, w, base) in &bases {
        g.bench_function(BenchmarkId::new("scaling-modes", n), |b| {
            b.iter(|| base.point(black_box(*w), false))
        });
    }
    for (np, w, base) in &pbases {
        g.bench_function(BenchmarkId::new("scaling-patches-respond", np), |b| {
            b.iter(|| base.respond(black_box(*w)))
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = common::criterion();
    targets = scaling
}
criterion_main!(benches);
