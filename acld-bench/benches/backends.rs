//! Per-frequency cost of each voltage backend on the paper's scenarios (one patch,
//! N5 = N3 = 12, near the first strong resonance): groups `paper`, `eigen`,
//! `newton`, `dual`, `clarabel`, each with the limit `free`/`inactive` (10x the free
//! optimum) and `active` (half of it) where the backend takes limits; and the
//! baseline `baseline/eigen2x2` (the closed-form 2x2 generalized eigenvalue).

mod common;

use acld_bench::{model, problems, scenario, SCENARIOS};
use acld_core::control::{ControlProblem, SolveOptions, SolverWorkspace, VoltageSolver};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::hint::black_box;

fn bench_solver(
    c: &mut Criterion,
    group: &str,
    solver: &dyn VoltageSolver,
    cases: &[(&str, bool)],
) {
    let mut g = c.benchmark_group(group);
    for name in SCENARIOS {
        let p = problems(&model(scenario(name, 12, 12)));
        for &(case, _) in cases {
            let opts: &SolveOptions = match case {
                "free" => &p.free,
                "inactive" => &p.inactive,
                "active" => &p.active,
                _ => unreachable!(),
            };
            // One caller-owned workspace, reused from solve to solve as in a sweep.
            let mut ws = SolverWorkspace::new();
            g.bench_with_input(BenchmarkId::new(case, name), &p.pencil, |b, prob| {
                b.iter(|| solver.solve(black_box(prob), opts, &mut ws).expect("solve"))
            });
        }
    }
    g.finish();
}

fn backends(c: &mut Criterion) {
    let free = [("free", false)];
    let limits = [("inactive", true), ("active", true)];
    bench_solver(c, "paper", &acld_direct::PaperRule, &free);
    bench_solver(c, "eigen", &acld_direct::EigenMaximizer::new(), &free);
    bench_solver(c, "newton", &acld_iterative::Newton::default(), &free);
    bench_solver(
        c,
        "dual",
        &acld_multi::Dual::new(Default::default()),
        &limits,
    );
    bench_solver(c, "clarabel", &acld_multi::Clarabel::default(), &limits);

    // Baseline: the 2x2 pencil's largest eigenvalue in closed form (what `eigen` computes).
    let mut g = c.benchmark_group("baseline");
    for name in SCENARIOS {
        let p = problems(&model(scenario(name, 12, 12))).pencil;
        g.bench_with_input(BenchmarkId::new("eigen2x2", name), &p, |b, p| {
            b.iter(|| eigen2x2(black_box(p)))
        });
    }
    g.finish();
}

/// `(lambda_max / (2 pi), V)` of a one-patch pencil, the textbook way.
fn eigen2x2(p: &ControlProblem) -> (f64, num_complex::Complex64) {
    let (lam, v) = common::eigen2x2(&p.dissipation, &p.reference);
    (lam / (2.0 * std::f64::consts::PI), v)
}

criterion_group! {
    name = benches;
    config = common::criterion();
    targets = backends
}
criterion_main!(benches);
