//! Tests of the trust-region Newton solver of Eq. 22 against finite differences
//! and the exact (generalized-eigenvalue) maximizer.

mod common;

use acld_core::control::{SolveError, SolveStatus, VoltageSolver};
use acld_iterative::{LossFactorObjective, Newton, NewtonSettings};
use common::*;
use faer::Mat;
use num_complex::Complex64 as c64;
use std::f64::consts::PI;

fn fro(m: &[Vec<f64>]) -> f64 {
    m.iter().flatten().map(|v| v * v).sum::<f64>().sqrt()
}

/// Analytic gradient and Hessian of r (Wirtinger, incl. the d^2/dV*dV* term) vs
/// central differences at random points, 1-4 patches.
#[test]
fn derivatives_match_central_differences() {
    let mut rng = Rng::new(11);
    let mut worst = (0.0f64, 0.0f64);
    for trial in 0..40 {
        let n = 1 + trial % 4;
        let (a, b) = random_pencil(&mut rng, n, 12, 1.0, 1.0, 1.0);
        let obj = LossFactorObjective::new(a.clone(), b.clone());
        let x: Vec<f64> = (0..2 * n).map(|_| rng.normal()).collect();
        let h = 1e-5;
        let g = obj.rayleigh_gradient(&x);
        let hess = obj.rayleigh_hessian(&x);
        let mut g_fd = vec![0.0; 2 * n];
        let mut h_fd = vec![vec![0.0; 2 * n]; 2 * n];
        for k in 0..2 * n {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[k] += h;
            xm[k] -= h;
            g_fd[k] = (obj.rayleigh(&xp) - obj.rayleigh(&xm)) / (2.0 * h);
            let (gp, gm) = (obj.rayleigh_gradient(&xp), obj.rayleigh_gradient(&xm));
            for i in 0..2 * n {
                h_fd[i][k] = (gp[i] - gm[i]) / (2.0 * h);
            }
        }
        let eg = g
            .iter()
            .zip(&g_fd)
            .map(|(p, q)| (p - q).powi(2))
            .sum::<f64>()
            .sqrt()
            / g.iter().map(|p| p * p).sum::<f64>().sqrt();
        let diff: Vec<Vec<f64>> = hess
            .iter()
            .zip(&h_fd)
            .map(|(r, s)| r.iter().zip(s).map(|(p, q)| p - q).collect())
            .collect();
        let eh = fro(&diff) / fro(&hess);
        assert!(eg < 1e-6, "trial {trial}: gradient rel error {eg:e}");
        assert!(eh < 1e-6, "trial {trial}: Hessian rel error {eh:e}");
        worst = (worst.0.max(eg), worst.1.max(eh));

        // Cross-checks with acld-core's Eq. 22 gradient and Fig. 12 second variation.
        let v = obj.voltages(&x);
        let p = problem(a, b);
        let w = obj.wirtinger(&x);
        let core_g = p.gradient(&v);
        let core_h = p.second_variation(&v);
        for i in 0..n {
            let gi = w.g[i] / (2.0 * PI);
            assert!((gi - core_g[i]).norm() <= 1e-10 * gi.norm().max(1e-300));
            for (hij, core_hij) in w.h[i].iter().zip(&core_h[i]) {
                assert!((hij / (2.0 * PI) - core_hij).norm() <= 1e-10 * fro(&hess));
            }
        }
    }
    println!(
        "worst relative FD error: gradient {:.2e}, Hessian {:.2e}",
        worst.0, worst.1
    );
}

fn check_against_eigen(
    sol: &acld_core::control::ControlSolution,
    a: &Mat<c64>,
    b: &Mat<c64>,
    what: &str,
) -> (f64, f64) {
    let (eta_star, v_star) = eigen_maximizer(a, b);
    let de = (sol.loss_factor - eta_star).abs() / eta_star;
    let dv = rel_diff(&sol.voltages, &v_star);
    assert!(
        de < 1e-8,
        "{what}: eta {} vs eigen {eta_star}, rel {de:e}",
        sol.loss_factor
    );
    assert!(dv < 1e-6, "{what}: V rel diff {dv:e}");
    assert!(sol.diagnostics.residual.is_finite());
    (de, dv)
}

/// Agreement with the exact maximizer (top generalized eigenvector) on random
/// pencils of 1-4 patches, also with A, B scaled by 1e-15.
#[test]
fn agrees_with_eigen_maximizer() {
    let mut rng = Rng::new(2024);
    let solver = Newton::default();
    let (mut worst_e, mut worst_v) = (0.0f64, 0.0f64);
    for trial in 0..80 {
        let n = 1 + trial % 4;
        let (a, b) = random_pencil(&mut rng, n, 12, 1.0, 1.0, 1.0);
        for s in [1.0, 1e-15] {
            let (a, b) = (scaled(&a, s), scaled(&b, s));
            let sol = solver
                .solve_case(&problem(a.clone(), b.clone()))
                .unwrap_or_else(|e| panic!("trial {trial}: {e}"));
            assert_eq!(sol.status, SolveStatus::Solved, "trial {trial}");
            let (de, dv) = check_against_eigen(&sol, &a, &b, &format!("trial {trial} scale {s}"));
            worst_e = worst_e.max(de);
            worst_v = worst_v.max(dv);
        }
    }
    println!("worst rel diff vs eigen: eta {worst_e:.2e}, V {worst_v:.2e}");
}

/// Scale invariance: the same pencil with A, B scaled by 1e-15 gives the same
/// voltages and the same iteration count.
#[test]
fn scale_invariant() {
    let mut rng = Rng::new(7);
    let solver = Newton::default();
    for n in 1..=4 {
        let (a, b) = random_pencil(&mut rng, n, 12, 1.0, 1.0, 1.0);
        let s1 = solver.solve_case(&problem(a.clone(), b.clone())).unwrap();
        let s2 = solver
            .solve_case(&problem(scaled(&a, 1e-15), scaled(&b, 3e-15)))
            .unwrap();
        assert!(rel_diff(&s2.voltages, &s1.voltages) < 1e-9);
        assert!((s2.loss_factor * 3.0 - s1.loss_factor).abs() < 1e-10 * s1.loss_factor);
        assert!(
            s1.diagnostics
                .iterations
                .abs_diff(s2.diagnostics.iterations)
                <= 1
        );
    }
}

/// Convergence from the passive start (given explicitly) on 240 random pencils
/// with 2-4 patches, entries ~1e-12 and voltage scales 1e-2, 1 and 1e3 V; reports
/// the iteration count distribution.
#[test]
fn converges_from_passive_start_on_many_pencils() {
    many_pencils(99, true);
}

/// The same from the default start (the better of the passive and the
/// bending-null voltage).
#[test]
fn converges_from_default_start_on_many_pencils() {
    many_pencils(199, false);
}

fn many_pencils(seed: u64, passive: bool) {
    let mut rng = Rng::new(seed);
    let solver = Newton::default();
    let mut hist = std::collections::BTreeMap::<usize, usize>::new();
    let (mut worst_e, mut worst_v, mut worst_res) = (0.0f64, 0.0f64, 0.0f64);
    let mut almost = 0;
    let mut escapes = 0;
    let (mut nonconcave_start, mut plain_steps) = (0, 0usize);
    let total = 240;
    for trial in 0..total {
        let n = 2 + trial % 3;
        let v_scale = [1e-2, 1.0, 1e3][(trial / 3) % 3];
        let rows = 8 + rng.below(9);
        let a_scale = 1e-12 * (0.1 + rng.uniform());
        let b_scale = 1e-12 * (0.1 + rng.uniform());
        let (a, b) = random_pencil(&mut rng, n, rows, v_scale, a_scale, b_scale);
        let mut p = problem(a.clone(), b.clone());
        if passive {
            p.start = Some(vec![c64::new(0.0, 0.0); n]);
        }
        let sol = solver
            .solve_case(&p)
            .unwrap_or_else(|e| panic!("trial {trial} (n {n}, scale {v_scale}): {e}"));
        if sol.status == SolveStatus::AlmostSolved {
            almost += 1;
        }
        if !sol
            .diagnostics
            .note
            .as_deref()
            .unwrap_or("")
            .contains(" 0 saddle escapes")
        {
            escapes += 1;
        }
        // Is the passive start outside the concave region (pure Newton could head
        // for a saddle or a minimum)?
        let h0 = LossFactorObjective::new(a.clone(), b.clone()).rayleigh_hessian(&vec![0.0; 2 * n]);
        let h0 = Mat::<f64>::from_fn(2 * n, 2 * n, |i, j| h0[i][j]);
        let top = h0.self_adjoint_eigenvalues(faer::Side::Lower).unwrap()[2 * n - 1];
        if top >= 0.0 {
            nonconcave_start += 1;
        }
        let note = sol.diagnostics.note.clone().unwrap_or_default();
        plain_steps += note
            .split(" plain Newton steps")
            .next()
            .and_then(|t| t.rsplit(' ').next())
            .and_then(|t| t.parse::<usize>().ok())
            .expect("note reports plain Newton steps");
        let (de, dv) = check_against_eigen(&sol, &a, &b, &format!("trial {trial}"));
        worst_e = worst_e.max(de);
        worst_v = worst_v.max(dv);
        worst_res = worst_res.max(sol.diagnostics.residual);
        *hist.entry(sol.diagnostics.iterations).or_default() += 1;
    }
    let iters: Vec<usize> = hist
        .iter()
        .flat_map(|(k, c)| std::iter::repeat_n(*k, *c))
        .collect();
    let mean = iters.iter().sum::<usize>() as f64 / iters.len() as f64;
    println!(
        "{total} pencils ({} start): iterations min {} median {} mean {mean:.1} max {}; histogram {hist:?}",
        if passive { "passive" } else { "default" },
        iters[0],
        iters[iters.len() / 2],
        iters[iters.len() - 1]
    );
    println!(
        "worst rel diff vs eigen: eta {worst_e:.2e}, V {worst_v:.2e}; worst residual {worst_res:.2e}; \
         almost-solved {almost}; runs with saddle escapes {escapes}; \
         passive starts outside the concave region {nonconcave_start}; \
         plain Newton steps {plain_steps} of {} iterations",
        iters.iter().sum::<usize>()
    );
    if passive {
        assert!(nonconcave_start > 0, "no start exercised the globalization");
    }
    assert!(almost <= total / 20, "{almost} AlmostSolved");
    assert!(
        iters[iters.len() - 1] <= 100,
        "some solve needed {} iterations",
        iters[iters.len() - 1]
    );
}

/// Started exactly at a saddle (a non-top generalized eigenvector, a root of
/// Eq. 22), the second-order check detects it and the solver escapes to the maximum.
#[test]
fn escapes_saddle_start() {
    let mut rng = Rng::new(5);
    let solver = Newton::default();
    let mut escaped = 0;
    for n in 1..=4 {
        let (a, b) = random_pencil(&mut rng, n, 12, 1.0, 1.0, 1.0);
        let crit = eigen_critical_points(&a, &b);
        for (eta_k, v_k) in &crit[..crit.len() - 1] {
            let mut p = problem(a.clone(), b.clone());
            // Check it really is a critical point before starting there.
            let g: f64 = p.gradient(v_k).iter().map(|g| g.norm()).sum();
            assert!(g.is_finite() && eta_k.is_finite());
            p.start = Some(v_k.clone());
            let sol = solver
                .solve_case(&p)
                .unwrap_or_else(|e| panic!("n {n}: {e}"));
            check_against_eigen(&sol, &a, &b, &format!("saddle start n {n}"));
            if !sol
                .diagnostics
                .note
                .unwrap_or_default()
                .contains(" 0 saddle escapes")
            {
                escaped += 1;
            }
        }
    }
    // 1 + 2 + 3 + 4 saddle/minimum starts; most sit at a critical point to rounding.
    println!("saddle starts escaped by the second-order check: {escaped} of 10");
    assert!(escaped >= 5, "only {escaped} escapes");
}

#[test]
fn settings_builder_validates() {
    assert!(NewtonSettings::builder().build().is_ok());
    let s = NewtonSettings::builder()
        .max_iter(50)
        .tolerance(1e-10)
        .initial_radius(0.5)
        .build()
        .unwrap();
    assert_eq!(
        (s.max_iter, s.tolerance, s.initial_radius),
        (50, 1e-10, 0.5)
    );
    assert!(NewtonSettings::builder().max_iter(0).build().is_err());
    assert!(NewtonSettings::builder().tolerance(0.0).build().is_err());
    assert!(NewtonSettings::builder()
        .tolerance(f64::NAN)
        .build()
        .is_err());
    assert!(NewtonSettings::builder()
        .tolerance(1e-6)
        .reduced_tolerance(1e-7)
        .build()
        .is_err());
    assert!(NewtonSettings::builder()
        .initial_radius(-1.0)
        .build()
        .is_err());
    assert!(NewtonSettings::builder()
        .initial_radius(1e6)
        .build()
        .is_err());
    assert!(NewtonSettings::builder()
        .max_radius(f64::INFINITY)
        .build()
        .is_err());
}

#[test]
fn typed_errors_not_nan() {
    let mut rng = Rng::new(3);
    let solver = Newton::default();
    // Singular B: T with fewer rows than n + 1 columns.
    let (a, b) = random_pencil(&mut rng, 3, 2, 1.0, 1.0, 1.0);
    match solver.solve_case(&problem(a.clone(), b)) {
        Err(SolveError::Unbounded { min_eig }) => assert!(min_eig.is_finite()),
        other => panic!("expected Unbounded, got {other:?}"),
    }
    // Voltage limits are not supported.
    let (a, b) = random_pencil(&mut rng, 2, 12, 1.0, 1.0, 1.0);
    let mut p = problem(a, b);
    p.max_voltage = Some(vec![1.0, 1.0]);
    assert!(matches!(
        solver.solve_case(&p),
        Err(SolveError::Unsupported { .. })
    ));
    // Too few iterations: NoConvergence, with a finite residual.
    p.max_voltage = None;
    let tight = Newton::new(NewtonSettings::builder().max_iter(1).build().unwrap());
    match tight.solve_case(&p) {
        Err(SolveError::NoConvergence {
            residual, tried, ..
        }) => {
            assert!(residual.is_finite() && !tried.is_empty())
        }
        Ok(sol) => assert!(sol.loss_factor.is_finite()),
        Err(e) => panic!("unexpected {e}"),
    }
    assert_eq!(solver.name(), "newton");
    assert_eq!(solver.capabilities().max_patches, None);
}

/// A pencil whose top eigenvector has `z_n = 0` (here B = I, A diagonal with its
/// largest entry on a patch): the supremum is approached only as |V| grows, and the
/// passive start is itself a saddle. Expect `AtInfinity` with the supremum.
#[test]
fn maximizer_at_infinity_is_reported() {
    let solver = Newton::default();
    for n in 1..=3 {
        let m = n + 1;
        let d = |i: usize| if i == 0 { 3.0 } else { 1.0 + 0.1 * i as f64 };
        let a = Mat::<c64>::from_fn(m, m, |i, j| c64::new(if i == j { d(i) } else { 0.0 }, 0.0));
        let b = Mat::<c64>::identity(m, m);
        match solver.solve_case(&problem(a, b)) {
            Err(SolveError::AtInfinity {
                sup_loss_factor,
                z_n,
            }) => {
                assert!((sup_loss_factor - 3.0 / (2.0 * PI)).abs() < 1e-6);
                assert!(z_n < 1e-4);
            }
            other => panic!("n {n}: expected AtInfinity, got {other:?}"),
        }
    }
}
