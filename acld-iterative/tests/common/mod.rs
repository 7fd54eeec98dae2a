//! Seeded random Hermitian PSD pencils and an independent exact maximizer
//! (largest generalized eigenvalue of (A, B) via Cholesky of B).
#![allow(dead_code)]

use faer::{Mat, Side};
use num_complex::Complex64 as c64;

pub use acld_testkit::{Problem, Rng, SolveCase};

fn random_psd(rng: &mut Rng, k: usize) -> Mat<c64> {
    let r = Mat::<c64>::from_fn(k, k, |_, _| rng.cnormal());
    r.adjoint() * &r
}

/// A = a_scale T^H P T, B = b_scale T^H Q T with random complex T (`rows` x (n+1))
/// whose voltage columns are divided by `v_scale` (so the maximizing V scales with it).
pub fn random_pencil(
    rng: &mut Rng,
    n: usize,
    rows: usize,
    v_scale: f64,
    a_scale: f64,
    b_scale: f64,
) -> (Mat<c64>, Mat<c64>) {
    let t = Mat::<c64>::from_fn(rows, n + 1, |_, j| {
        let c = rng.cnormal();
        if j < n {
            c / v_scale
        } else {
            c
        }
    });
    let p = random_psd(rng, rows);
    let q = random_psd(rng, rows);
    let herm = |m: Mat<c64>, s: f64| {
        let k = m.nrows();
        Mat::<c64>::from_fn(k, k, |i, j| (m[(i, j)] + m[(j, i)].conj()) * (0.5 * s))
    };
    (
        herm(t.adjoint() * &p * &t, a_scale),
        herm(t.adjoint() * &q * &t, b_scale),
    )
}

pub fn problem(a: Mat<c64>, b: Mat<c64>) -> Problem {
    Problem::pencil(a, b)
}

/// All generalized eigenpairs (ascending): loss factors lambda / (2 pi) and V = z[..n] / z[n].
pub fn eigen_critical_points(a: &Mat<c64>, b: &Mat<c64>) -> Vec<(f64, Vec<c64>)> {
    let m = a.nrows();
    let llt = b.llt(Side::Lower).expect("B positive definite");
    let l = llt.L();
    // C = L^-1 A L^-H = L^-1 (L^-1 A)^H for Hermitian A.
    let mut y = a.clone();
    l.solve_lower_triangular_in_place(y.as_mut());
    let mut c = y.adjoint().to_owned();
    l.solve_lower_triangular_in_place(c.as_mut());
    let c = Mat::<c64>::from_fn(m, m, |i, j| (c[(i, j)] + c[(j, i)].conj()) * 0.5);
    let eig = c.self_adjoint_eigen(Side::Lower).expect("eigen");
    let s = eig.S().column_vector();
    let mut z = eig.U().to_owned();
    l.adjoint().solve_upper_triangular_in_place(z.as_mut());
    (0..m)
        .map(|k| {
            let zn = z[(m - 1, k)];
            let v = (0..m - 1).map(|i| z[(i, k)] / zn).collect();
            (s[k].re / (2.0 * std::f64::consts::PI), v)
        })
        .collect()
}

/// The global maximizer (top eigenpair).
pub fn eigen_maximizer(a: &Mat<c64>, b: &Mat<c64>) -> (f64, Vec<c64>) {
    eigen_critical_points(a, b).pop().unwrap()
}

pub fn rel_diff(x: &[c64], y: &[c64]) -> f64 {
    let d: f64 = x
        .iter()
        .zip(y)
        .map(|(a, b)| (a - b).norm_sqr())
        .sum::<f64>()
        .sqrt();
    let s: f64 = y.iter().map(|b| b.norm_sqr()).sum::<f64>().sqrt();
    d / s.max(f64::MIN_POSITIVE)
}

pub fn scaled(m: &Mat<c64>, s: f64) -> Mat<c64> {
    Mat::<c64>::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)] * s)
}
