//! Shared helpers: random pencils (from the shared seeded generator, scrambled
//! seeds), an independent unconstrained maximizer (Cholesky route) and the limit
//! check.

use acld_core::control::ControlSolution;
use faer::{Mat, Side};
use num_complex::Complex64 as c64;
use std::f64::consts::PI;

pub use acld_testkit::{Problem, Rng, SolveCase};

fn mul_h(x: &Mat<c64>, m: &Mat<c64>, y: &Mat<c64>) -> Mat<c64> {
    // X^H M Y
    let (k, r, s) = (x.nrows(), x.ncols(), y.ncols());
    let my = Mat::from_fn(k, s, |i, j| {
        (0..k).map(|l| m[(i, l)] * y[(l, j)]).sum::<c64>()
    });
    Mat::from_fn(r, s, |i, j| {
        (0..k).map(|l| x[(l, i)].conj() * my[(l, j)]).sum::<c64>()
    })
}

/// A random pencil for `n` patches: `T` is `12 x (n+1)` complex with voltage
/// columns scaled so that the optimal voltages are O(10-1000) V; `P` PSD of
/// rank 8 (scaled so eta is O(0.01-1)), `Q` full-rank PSD; then scaled so that
/// `tr B ~ 1e-12`.
pub fn random_problem(n: usize, seed: u64) -> Problem {
    let mut rng = Rng::scrambled(seed);
    let rows = 12;
    let colscale: Vec<f64> = (0..=n)
        .map(|k| {
            if k < n {
                10f64.powf(-1.0 - 2.0 * rng.uniform())
            } else {
                1.0
            }
        })
        .collect();
    let t = Mat::from_fn(rows, n + 1, |_, j| rng.cnormal() * colscale[j]);
    let rp = Mat::from_fn(8, rows, |_, _| rng.cnormal());
    let rq = Mat::from_fn(rows, rows, |_, _| rng.cnormal());
    let ident = Mat::<c64>::identity(8, 8);
    let identq = Mat::<c64>::identity(rows, rows);
    let mut p = mul_h(&rp, &ident, &rp);
    let mut q = mul_h(&rq, &identq, &rq);
    for i in 0..rows {
        q[(i, i)] += c64::new(0.5, 0.0);
        for j in 0..rows {
            p[(i, j)] *= 0.05;
        }
    }
    let a = mul_h(&t, &p, &t);
    let b = mul_h(&t, &q, &t);
    let tr: f64 = (0..=n).map(|i| b[(i, i)].re).sum();
    let s = 1e-12 / tr * (1.0 + rng.uniform());
    let scale = |m: &Mat<c64>| {
        let big = m.nrows();
        Mat::from_fn(big, big, |i, j| {
            // exact Hermitian symmetry
            if i <= j {
                m[(i, j)] * s
            } else {
                m[(j, i)].conj() * s
            }
        })
    };
    Problem::pencil(scale(&a), scale(&b))
}

/// The top generalized eigenpair of a Hermitian pencil `(a, b)`, `b` positive
/// definite, by an independent route: Cholesky `b = L L^H`, Hermitian eigen of
/// `L^-1 a L^-H`, no scaling. Returns `(lambda, z)` with `z^H b z = 1`.
pub fn top_by_cholesky(a: &Mat<c64>, b: &Mat<c64>) -> (f64, Vec<c64>) {
    let n1 = a.nrows();
    let llt = b.llt(Side::Lower).expect("B positive definite");
    let l = llt.L().to_owned();
    // Solve L Y = A, then C = Y L^-H via (L^-1 Y^H)^H.
    let linv = {
        let mut inv = Mat::<c64>::zeros(n1, n1);
        for c in 0..n1 {
            for i in 0..n1 {
                let mut s = if i == c {
                    c64::new(1.0, 0.0)
                } else {
                    c64::new(0.0, 0.0)
                };
                for k in 0..i {
                    s -= l[(i, k)] * inv[(k, c)];
                }
                inv[(i, c)] = s / l[(i, i)];
            }
        }
        inv
    };
    let c = Mat::from_fn(n1, n1, |i, j| {
        let mut s = c64::new(0.0, 0.0);
        for k in 0..n1 {
            for m in 0..n1 {
                s += linv[(i, k)] * a[(k, m)] * linv[(j, m)].conj();
            }
        }
        s
    });
    let c = Mat::from_fn(n1, n1, |i, j| (c[(i, j)] + c[(j, i)].conj()) * 0.5);
    let evd = c.self_adjoint_eigen(Side::Lower).unwrap();
    let u = evd.U();
    let lambda = evd.S().column_vector()[n1 - 1].re;
    let top: Vec<c64> = (0..n1).map(|i| u[(i, n1 - 1)]).collect();
    // z = L^-H u
    let mut z = vec![c64::new(0.0, 0.0); n1];
    for i in (0..n1).rev() {
        let mut s = top[i];
        for k in i + 1..n1 {
            s -= l[(k, i)].conj() * z[k];
        }
        z[i] = s / l[(i, i)].conj();
    }
    (lambda, z)
}

/// The unconstrained maximizer by the independent route of [`top_by_cholesky`].
/// Returns `(V, eta)`.
pub fn unconstrained_reference(p: &Problem) -> (Vec<c64>, f64) {
    let n1 = p.dissipation.nrows();
    let (_, z) = top_by_cholesky(&p.dissipation, &p.reference);
    let v: Vec<c64> = (0..n1 - 1).map(|i| z[i] / z[n1 - 1]).collect();
    let eta = p.loss_factor(&v);
    (v, eta)
}

/// Largest `|V_k| / Vmax_k - 1` (positive where a limit is violated).
pub fn limit_excess(p: &Problem, s: &ControlSolution) -> f64 {
    let vmax = p.max_voltage.as_ref().expect("limits");
    s.voltages
        .iter()
        .zip(vmax)
        .map(|(v, m)| v.norm() / m - 1.0)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Limits `Vmax_k = factor_k |V*_k|` relative to the unconstrained maximizer.
pub fn with_limits(mut p: Problem, factors: &[f64]) -> Problem {
    let (v, _) = unconstrained_reference(&p);
    p.max_voltage = Some(v.iter().zip(factors).map(|(v, f)| v.norm() * f).collect());
    p
}

/// Relative difference.
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// eta on `|V| = Vmax`: a dense phase grid, then golden-section refinement.
pub fn brute_force_one_patch(p: &Problem, vmax: f64) -> (f64, c64) {
    let f = |th: f64| p.loss_factor(&[c64::from_polar(vmax, th)]);
    let m = 20_000;
    let h = 2.0 * PI / m as f64;
    let (mut best, mut th_best) = (f64::NEG_INFINITY, 0.0);
    for i in 0..m {
        let th = i as f64 * h;
        let v = f(th);
        if v > best {
            best = v;
            th_best = th;
        }
    }
    let (mut lo, mut hi) = (th_best - h, th_best + h);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..200 {
        let a = hi - g * (hi - lo);
        let b = lo + g * (hi - lo);
        if f(a) > f(b) {
            hi = b;
        } else {
            lo = a;
        }
    }
    let th = 0.5 * (lo + hi);
    (f(th).max(best), c64::from_polar(vmax, th))
}
