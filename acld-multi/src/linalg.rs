//! Small dense helpers on `faer` matrices; the pencil's own linear algebra
//! (validation, whitening, the 2x2 closed form, the verdicts) is
//! [`acld_core::pencil`], shared with the other backends.

use acld_core::control::SolveError;
use acld_core::pencil::Whitening;
use faer::Mat;
use num_complex::Complex64 as c64;

pub(crate) use acld_core::pencil::hermitian_eig_desc as heig_desc;
pub(crate) use acld_core::pencil::hermitian_form as form;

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
/// definite, as the Hermitian eigenproblem of `W^H A W` with the whitening
/// `W = S L^{-H}` of [`Whitening`] (`S B S = L L^H`), so that `X = W U` is
/// `B`-orthonormal. The equilibration makes the singularity verdict independent of
/// the voltage scaling (a tiny limit `Vmax` leaves `B_00` tiny, not `B` singular).
pub(crate) struct Whitener {
    /// `W`, `(n+1) x (n+1)`.
    pub w: Mat<c64>,
}

impl Whitener {
    /// Whitens `B`; [`SolveError::Unbounded`] when `B` is (numerically) singular.
    pub fn new(b: &Mat<c64>) -> Result<Self, SolveError> {
        let wh = Whitening::new(b, b)?;
        Ok(Self { w: wh.w() })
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
