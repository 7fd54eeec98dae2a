//! Small dense helpers: Hermitian eigen-decomposition and the generalized
//! Hermitian eigenproblem `A x = lambda B x` through a whitening of `B`.

use acld_core::control::SolveError;
use faer::{Mat, Side};
use num_complex::Complex64 as c64;

/// Relative size of the smallest eigenvalue of the equilibrated `B`
/// (`S B S`, `S = diag(1 / sqrt(B_ii))`) below which `B` is taken as singular
/// (the loss factor is then unbounded).
pub(crate) const B_SINGULAR: f64 = 1e-13;

/// Eigen-decomposition of the 2x2 Hermitian `[[c00, c01], [conj c01, c11]]`:
/// eigenvalues descending and the matching orthonormal eigenvectors (`vecs[k]` is
/// the k-th). Closed form, free of cancellation in the gap and the eigenvectors
/// (the gap is `2 hypot((c00 - c11) / 2, |c01|)`, a sum of squares).
pub(crate) fn heig2(c00: f64, c11: f64, c01: c64) -> ([f64; 2], [[c64; 2]; 2]) {
    let zero = c64::new(0.0, 0.0);
    let mean = 0.5 * (c00 + c11);
    let delta = 0.5 * (c00 - c11);
    let h = delta.hypot(c01.norm());
    // Of the two null vectors of C - (mean + h) I, the one without cancellation.
    let y = if h == 0.0 {
        [c64::new(1.0, 0.0), zero]
    } else if delta >= 0.0 {
        [c64::new(delta + h, 0.0), c01.conj()]
    } else {
        [c01, c64::new(h - delta, 0.0)]
    };
    let ny = (y[0].norm_sqr() + y[1].norm_sqr()).sqrt();
    let top = [y[0] / ny, y[1] / ny];
    let bottom = [-top[1].conj(), top[0].conj()];
    ([mean + h, mean - h], [top, bottom])
}

/// Eigenvalues (descending) and the matching orthonormal eigenvectors (columns)
/// of the Hermitian part of `m` (closed form for 2x2, faer otherwise).
pub(crate) fn heig_desc(m: &Mat<c64>) -> Result<(Vec<f64>, Mat<c64>), SolveError> {
    let n = m.nrows();
    if n == 2 {
        let c01 = (m[(0, 1)] + m[(1, 0)].conj()) * 0.5;
        let (vals, vecs) = heig2(m[(0, 0)].re, m[(1, 1)].re, c01);
        return Ok((vals.to_vec(), Mat::from_fn(2, 2, |i, j| vecs[j][i])));
    }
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
/// `W = S Q diag(s)^(-1/2)`, where `S = diag(1 / sqrt(B_ii))` equilibrates `B` and
/// `S B S = Q diag(s) Q^H`, so that `X = W U` is `B`-orthonormal (`X^H B X = I`).
/// The equilibration makes the singularity verdict and the accuracy independent of
/// the voltage scaling (a tiny limit `Vmax` leaves `B_00` tiny, not `B` singular).
pub(crate) struct Whitener {
    /// `W`, `(n+1) x (n+1)`.
    pub w: Mat<c64>,
}

impl Whitener {
    /// Whitens `B`; [`SolveError::Unbounded`] when `B` is (numerically) singular,
    /// judged on the equilibrated `S B S` (smallest eigenvalue relative to the largest).
    pub fn new(b: &Mat<c64>) -> Result<Self, SolveError> {
        let n = b.nrows();
        let mut d = Vec::with_capacity(n);
        for i in 0..n {
            let di = 1.0 / b[(i, i)].re.sqrt();
            // A non-positive diagonal entry of a PSD B means B is singular.
            if !(b[(i, i)].re > 0.0 && di.is_finite()) {
                return Err(SolveError::Unbounded { min_eig: 0.0 });
            }
            d.push(di);
        }
        let be = Mat::from_fn(n, n, |i, j| b[(i, j)] * (d[i] * d[j]));
        let (s, q) = heig_desc(&be)?;
        let smax = s[0];
        let smin = s[n - 1];
        if !(smax > 0.0) || !(smin > B_SINGULAR * smax) {
            return Err(SolveError::Unbounded {
                min_eig: if smax > 0.0 {
                    (smin / smax).max(0.0)
                } else {
                    0.0
                },
            });
        }
        let w = Mat::from_fn(n, n, |i, j| q[(i, j)] * (d[i] / s[j].sqrt()));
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
