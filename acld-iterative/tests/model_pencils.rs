//! Newton on the model's own pencils: the simply supported beam with 1 to 8 of the
//! paper's patches, as in the scaling bench (`patches-newton/P`), against the exact
//! maximizer `acld_direct::EigenMaximizer`; and synthetic pencils whose `B` is
//! nearly singular, the condition that made the former diagonally scaled problem
//! stall above its tolerance.

mod common;

use acld_core::control::{SolveError, SolveStatus};
use acld_core::{Layout, Model, Patch};
use acld_direct::EigenMaximizer;
use acld_iterative::Newton;
use common::*;
use faer::{Mat, Side};
use num_complex::Complex64 as c64;
use std::f64::consts::PI;

/// paper-ss with N5 = N3 = 12 and `count` patches spread as in the benches
/// (`acld_bench::with_patches`: each 80% of its `1 / count` share).
fn paper_ss(count: usize) -> Model {
    let mut s = acld_core::scenarios::builtin("paper-ss").expect("built-in");
    s.modes.flexural = 12;
    s.modes.longitudinal = 12;
    if count > 1 {
        let share = 1.0 / count as f64;
        s.patches = (0..count)
            .map(|k| {
                let start = (k as f64 + 0.1) * share;
                Patch::paper(start, start + 0.8 * share)
            })
            .collect();
    }
    Model::new(&Layout::new(s).expect("layout")).expect("model")
}

/// Condition number of the unit-diagonal `D B D`.
fn condition_of_b(p: &Problem) -> f64 {
    let b = &p.reference;
    let m = b.nrows();
    let d: Vec<f64> = (0..m).map(|i| 1.0 / b[(i, i)].re.sqrt()).collect();
    let bt = Mat::<c64>::from_fn(m, m, |i, j| b[(i, j)] * (d[i] * d[j]));
    let e = bt
        .self_adjoint_eigenvalues(Side::Lower)
        .expect("eigenvalues");
    e[m - 1] / e[0]
}

/// Newton against eigen on one problem: `Solved`, `V` to `1e-8`, and `eta` to
/// `1e-8` or, when `B` is ill-conditioned, to the rounding of the loss factor
/// itself: `z^H B z` at the maximizer is a small difference of large terms, so two
/// evaluations at the same `V` in different summation orders differ by up to about
/// `eps cond(D B D)` (`4e-8` was seen at `cond = 3e9`, eight patches at 59 Hz).
fn check(label: &str, p: &Problem) -> (f64, f64, usize) {
    let s = Newton::default().solve_case(p);
    let e = match EigenMaximizer::new().solve_case(p) {
        Ok(e) => e,
        // A symmetric layout at an antisymmetric mode: the maximizer has z_n = 0.
        Err(SolveError::AtInfinity {
            sup_loss_factor, ..
        }) => {
            match s {
                Err(SolveError::AtInfinity {
                    sup_loss_factor: sup,
                    z_n,
                }) => {
                    let d = (sup - sup_loss_factor).abs() / sup_loss_factor;
                    assert!(d < 1e-6 && z_n < 1e-4, "{label}: sup {sup} z_n {z_n:e}");
                }
                other => panic!("{label}: eigen says at infinity, newton {other:?}"),
            }
            return (0.0, 0.0, 0);
        }
        Err(err) => panic!("{label}: eigen: {err}"),
    };
    let s = s.unwrap_or_else(|err| panic!("{label}: newton: {err}"));
    assert_eq!(
        s.status,
        SolveStatus::Solved,
        "{label}: {:?}",
        s.diagnostics
    );
    let dv = rel_diff(&s.voltages, &e.voltages);
    let de = (s.loss_factor - e.loss_factor).abs() / e.loss_factor;
    let eta_tol = 1e-8f64.max(10.0 * f64::EPSILON * condition_of_b(p));
    assert!(dv < 1e-8, "{label}: V rel diff {dv:e}");
    assert!(
        de < eta_tol,
        "{label}: eta rel diff {de:e} (tolerance {eta_tol:e})"
    );
    (dv, de, s.diagnostics.iterations)
}

/// The scaling bench's problems: paper-ss with 1, 2, 4 and 8 patches at the
/// frequency of the largest passive kinetic energy on its 1 Hz grid (63, 62, 60 and
/// 59 Hz). Eight patches used to end in `NoConvergence` ("trust region stalled",
/// residual 4.2): with `D B D` at condition 3e9 the residual of the diagonally
/// scaled problem could not fall below about 5 even at the exact maximizer.
#[test]
fn scaling_bench_problems_agree_with_eigen() {
    for (count, f_hz) in [(1, 63.0), (2, 62.0), (4, 60.0), (8, 59.0)] {
        let p: Problem = paper_ss(count)
            .control_problem(2.0 * PI * f_hz)
            .expect("problem")
            .into();
        let (dv, de, iterations) = check(&format!("{count} patches at {f_hz} Hz"), &p);
        println!(
            "{count} patches at {f_hz} Hz: cond(B~) {:.1e}, V rel diff {dv:.1e}, eta rel diff {de:.1e}, {iterations} iterations",
            condition_of_b(&p)
        );
        // The default start (bending-null voltage) is a few Newton steps away.
        assert!(iterations <= 6, "{count} patches: {iterations} iterations");
    }
}

/// The same layouts over 20 Hz to 1 kHz, resonant and off-resonant.
#[test]
fn patch_layouts_over_frequency_agree_with_eigen() {
    let mut worst = (0.0f64, 0.0f64, 0usize);
    for count in [1, 2, 4, 8] {
        let model = paper_ss(count);
        for f_hz in (20..=1000).step_by(49) {
            let p: Problem = model
                .control_problem(2.0 * PI * f_hz as f64)
                .expect("problem")
                .into();
            let (dv, de, it) = check(&format!("{count} patches at {f_hz} Hz"), &p);
            if it > 8 {
                println!("{count} patches at {f_hz} Hz: {it} iterations");
            }
            worst = (worst.0.max(dv), worst.1.max(de), worst.2.max(it));
        }
    }
    println!(
        "worst V rel diff {:.1e}, eta rel diff {:.1e}, iterations {}",
        worst.0, worst.1, worst.2
    );
}

/// Random pencils whose `B` is nearly singular (condition 1e4 to 1e12): a rank-`n`
/// part plus a small full-rank one. The maximizer sits near the null direction of
/// the rank-`n` part, where `z^H B z` is small.
#[test]
fn nearly_singular_reference_forms() {
    let mut rng = Rng::new(77);
    let (mut conds, mut worst) = ((f64::INFINITY, 0.0f64), (0.0f64, 0.0f64, 0usize));
    for trial in 0..24 {
        let n = 1 + trial % 4;
        let eps = [1e-6, 1e-8, 1e-10][(trial / 4) % 3];
        let (a, b_full) = random_pencil(&mut rng, n, 12, 1.0, 1.0, 1.0);
        let (_, b_low) = random_pencil(&mut rng, n, n, 1.0, 1.0, 1.0);
        let m = n + 1;
        let b = Mat::<c64>::from_fn(m, m, |i, j| b_low[(i, j)] + b_full[(i, j)] * eps);
        let p = problem(a, b);
        let cond = condition_of_b(&p);
        assert!(
            cond > 1e3,
            "trial {trial}: cond {cond:e} not ill-conditioned"
        );
        let (dv, de, it) = check(&format!("trial {trial} (n {n}, cond {cond:.1e})"), &p);
        conds = (conds.0.min(cond), conds.1.max(cond));
        worst = (worst.0.max(dv), worst.1.max(de), worst.2.max(it));
    }
    println!(
        "cond(B~) {:.1e} to {:.1e}: worst V rel diff {:.1e}, eta rel diff {:.1e}, iterations {}",
        conds.0, conds.1, worst.0, worst.1, worst.2
    );
}
