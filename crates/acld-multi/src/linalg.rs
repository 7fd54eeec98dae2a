//! Small dense helpers: Hermitian eigen-decomposition and the generalized
//! Hermitian eigenproblem `A x = lambda B x` through a whitening of `B`.

use acld_core::control::SolveError;
use faer::{Mat, Side};
use num_complex::Complex64 as c64;

/// Relative size of the smallest eigenvalue of `B` below which `B` is taken as
/// singular (the loss factor is then unbounded).
pub(crate) const B_SINGULAR: f64 = 1e-13;

/// Eigenvalues (descending) and the matching orthonormal eigenvectors (columns)
/// of the Hermitian part of `m`.
pub(crate) fn heig_desc(m: &Mat<c64>) -> Result<(Vec<f64>, Mat<c64>), SolveError> {
    let n = m.nrows();
    let h = Mat::from_fn(n, n, |i, j| (m[(i, j)] + m[(j, i)].conj()) * 0.5);
    let evd = h
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| SolveError::Failed {
            solver: "dual".into(),
            status: format!("Hermitian eigen-decomposition failed: {e:?}"),
        })?;
    let s = evd.S().column_vector();
    let u = evd.U();
    let vals: Vec<f64> = (0..n).rev().map(|j| s[j].re).collect();
    let vecs = Mat::from_fn(n, n, |i, j| u[(i, n - 1 - j)]);
    Ok((vals, vecs))
}

/// `C = X^H M X` for square `M` and `X` (`X` may be rectangular: `M` is `k x k`, `X` is `k x r`).
pub(crate) fn congruence(m: &Mat<c64>, x: &Mat<c64>) -> Mat<c64> {
    let (k, r) = (x.nrows(), x.ncols());
    let mx = Mat::from_fn(k, r, |i, j| {
        (0..k).map(|l| m[(i, l)] * x[(l, j)]).sum::<c64>()
    });
    Mat::from_fn(r, r, |i, j| {
        (0..k).map(|l| x[(l, i)].conj() * mx[(l, j)]).sum::<c64>()
    })
}

/// `M x` for a column vector.
pub(crate) fn matvec(m: &Mat<c64>, x: &[c64]) -> Vec<c64> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)] * x[j]).sum())
        .collect()
}

/// Column `j` of `m`.
pub(crate) fn col(m: &Mat<c64>, j: usize) -> Vec<c64> {
    (0..m.nrows()).map(|i| m[(i, j)]).collect()
}

/// The generalized Hermitian eigenproblem `A x = lambda B x` with `B` positive
/// definite, solved as the Hermitian eigenproblem of `W^H A W` with
/// `W = Q diag(s)^(-1/2)` from `B = Q diag(s) Q^H`, so that `X = W U` is
/// `B`-orthonormal (`X^H B X = I`).
pub(crate) struct Whitener {
    /// `W`, `(n+1) x (n+1)`.
    pub w: Mat<c64>,
}

impl Whitener {
    /// Whitens `B`; [`SolveError::Unbounded`] when `B` is (numerically) singular.
    pub fn new(b: &Mat<c64>) -> Result<Self, SolveError> {
        let (s, q) = heig_desc(b)?;
        let n = s.len();
        let smax = s[0];
        let smin = s[n - 1];
        if !(smax > 0.0) || smin <= B_SINGULAR * smax {
            return Err(SolveError::Unbounded {
                min_eig: if smax > 0.0 { smin / smax } else { 0.0 },
            });
        }
        let w = Mat::from_fn(n, n, |i, j| q[(i, j)] / s[j].sqrt());
        Ok(Self { w })
    }

    /// `W^H M W`.
    pub fn whiten(&self, m: &Mat<c64>) -> Mat<c64> {
        congruence(m, &self.w)
    }

    /// `x = W u`.
    pub fn unwhiten(&self, u: &[c64]) -> Vec<c64> {
        matvec(&self.w, u)
    }
}

/// `z^H M z` (real part).
pub(crate) fn form(m: &Mat<c64>, z: &[c64]) -> f64 {
    acld_core::control::hermitian_form(m, z)
}
