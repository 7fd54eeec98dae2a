//! Cost of one frequency point's response and pencil by each discretization
//! (group `discretization`): assumed modes (`Model::respond`, which forms the
//! pencil) at 12/12, 24/24, 48/48, and finite elements (`FiniteElements::respond`
//! and `pencil_into`, the unpivoted skyline `L D L^T`) at 20, 30, 40, 80, 160
//! elements and the pivoting band LU at 30; the measures (host kinetic energy and
//! sound power of one response) by each; and the
//! factorization alone on the 40-element dynamic stiffness: the banded LU,
//! faer's dense LU and faer's sparse LU (symbolic analysis reused).

use acld_bench::{layout, model, omega, scenario};
use acld_core::fe::{band_solve, FiniteElements};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use faer::prelude::Solve;
use faer::sparse::linalg::solvers::{Lu, SymbolicLu};
use faer::sparse::{SparseColMat, Triplet};
use faer::Mat;
use num_complex::Complex64 as c64;
use std::hint::black_box;

const SCENARIO: &str = "paper-ss";
const FREQ_HZ: f64 = 640.0;

fn discretization(c: &mut Criterion) {
    let w = omega(FREQ_HZ);
    let mut g = c.benchmark_group("discretization");
    for n in [12, 24, 48] {
        let mut s = scenario(SCENARIO, n, n);
        s.discretization.method = acld_core::layout::Method::Modes;
        let m = model(s);
        let mut ws = m.workspace();
        g.bench_function(BenchmarkId::new("assumed-modes", n), |b| {
            b.iter(|| m.respond(black_box(w), &mut ws).expect("respond"))
        });
    }
    for n in [20, 30, 40, 80, 160] {
        let m = FiniteElements::new(&layout(scenario(SCENARIO, 12, 12)), n).expect("fe");
        let mut ws = m.workspace();
        g.bench_function(BenchmarkId::new("finite-elements", n), |b| {
            b.iter(|| {
                m.respond(black_box(w), &mut ws).expect("respond");
                m.pencil_into(w, &mut ws);
            })
        });
    }
    // The default discretization (order 8 at 10 elements): the treated beam and the bare one.
    for (tag, bare) in [("default", false), ("default-bare", true)] {
        let mut s = scenario(SCENARIO, 12, 12);
        s.discretization = acld_core::layout::Discretization::default();
        if bare {
            s = s.bare(1e-3);
        }
        let m = FiniteElements::new(&layout(s), 10).expect("fe");
        let mut ws = m.workspace();
        g.bench_function(BenchmarkId::new("finite-elements", tag), |b| {
            b.iter(|| {
                m.respond(black_box(w), &mut ws).expect("respond");
                m.pencil_into(w, &mut ws);
            })
        });
    }
    // The straightforward path (whole band, partial pivoting) at 30 elements.
    let m = FiniteElements::new(&layout(scenario(SCENARIO, 12, 12)), 30).expect("fe");
    let mut ws = m.workspace();
    g.bench_function(BenchmarkId::new("finite-elements-pivoting", 30), |b| {
        b.iter(|| {
            m.respond_pivoting(black_box(w), &mut ws).expect("respond");
            m.pencil_into(w, &mut ws);
        })
    });
    // The measures of the passive response: host kinetic energy and sound power.
    m.respond(w, &mut ws).expect("respond");
    let mut q = vec![c64::new(0.0, 0.0); m.n_dof()];
    let v0 = [c64::new(0.0, 0.0)];
    g.bench_function(BenchmarkId::new("fe-measures", 30), |b| {
        b.iter(|| {
            m.amplitudes_into(&ws, &v0, &mut q);
            (m.kinetic_energy(w, &q), m.sound_power(black_box(w), &q))
        })
    });
    let am = model({
        let mut s = scenario(SCENARIO, 12, 12);
        s.discretization.method = acld_core::layout::Method::Modes;
        s
    });
    let mut aws = am.workspace();
    am.respond(w, &mut aws).expect("respond");
    let rad = am.radiator();
    let mut rws = rad.workspace();
    let mut qa = vec![c64::new(0.0, 0.0); am.n_dof()];
    g.bench_function(BenchmarkId::new("am-measures", 12), |b| {
        b.iter(|| {
            aws.response().amplitudes_into(&v0, &mut qa);
            rad.prepare(black_box(w), &mut rws);
            (
                am.kinetic_energy(w, &qa),
                rad.sound_power(&rws, &qa[..am.n_flexural()]),
            )
        })
    });

    // The factorization alone, 40 elements, two right-hand sides.
    let m = FiniteElements::new(&layout(scenario(SCENARIO, 12, 12)), 40).expect("fe");
    let (n, half) = (m.n_dof(), m.half_bandwidth());
    let gm = c64::new(7.0e5, 6.0e5);
    let w2 = w * w;
    let entry = |i: usize, j: usize| {
        c64::new(m.stiffness.get(i, j) - w2 * m.mass.get(i, j), 0.0) + gm * m.shear[0].get(i, j)
    };
    let rhs: Vec<c64> = (0..n)
        .flat_map(|i| [c64::new(m.control[0][i], 0.0), m.load[i]])
        .collect();
    let mut band = vec![c64::new(0.0, 0.0); n * (3 * half + 1)];
    let mut x = rhs.clone();
    let mut reach = vec![0; n];
    g.bench_function(BenchmarkId::new("lu-banded", n), |b| {
        b.iter(|| {
            band.fill(c64::new(0.0, 0.0));
            for i in 0..n {
                for j in i.saturating_sub(half)..(i + half + 1).min(n) {
                    band[i * (3 * half + 1) + j + half - i] = entry(i, j);
                }
            }
            x.copy_from_slice(&rhs);
            band_solve(&mut band, n, half, &mut x, 2, &mut reach)
        })
    });
    let b_mat = Mat::<c64>::from_fn(n, 2, |i, c| rhs[2 * i + c]);
    g.bench_function(BenchmarkId::new("lu-faer-dense", n), |b| {
        b.iter(|| {
            let z = Mat::<c64>::from_fn(n, n, entry);
            z.partial_piv_lu().solve(&b_mat)
        })
    });
    let triplets: Vec<Triplet<usize, usize, c64>> = (0..n)
        .flat_map(|i| (i.saturating_sub(half)..(i + half + 1).min(n)).map(move |j| (i, j)))
        .filter(|&(i, j)| entry(i, j) != c64::new(0.0, 0.0))
        .map(|(i, j)| Triplet::new(i, j, entry(i, j)))
        .collect();
    let sp = SparseColMat::<usize, c64>::try_new_from_triplets(n, n, &triplets).expect("sparse");
    let symbolic = SymbolicLu::try_new(sp.symbolic()).expect("symbolic");
    g.bench_function(BenchmarkId::new("lu-faer-sparse", n), |b| {
        b.iter(|| {
            let sp =
                SparseColMat::<usize, c64>::try_new_from_triplets(n, n, &triplets).expect("sparse");
            let lu = Lu::try_new_with_symbolic(symbolic.clone(), sp.as_ref()).expect("lu");
            lu.solve(&b_mat)
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = common::criterion();
    targets = discretization
}
criterion_main!(benches);

mod common;
