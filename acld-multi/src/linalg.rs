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

/// Largest size [`jacobi_eig_desc`] takes (the dual's `C(mu)` of up to 7 patches).
pub(crate) const JACOBI_MAX: usize = 8;

/// Eigen-decomposition of a small Hermitian matrix (`n <= JACOBI_MAX`) by cyclic
/// complex Jacobi rotations on the stack, eigenvalues descending, orthonormal
/// eigenvectors in the columns: the same result as [`heig_desc`] (backward stable,
/// eigenvectors up to phase), without faer's workspace set-up, which dominates
/// at `n = 3` (the dual's per-point call). `None` for a larger or non-finite matrix.
pub(crate) fn jacobi_eig_desc(m: &Mat<c64>) -> Option<(Vec<f64>, Mat<c64>)> {
    const N: usize = JACOBI_MAX;
    let n = m.nrows();
    if n == 0 || n > N || m.ncols() != n {
        return None;
    }
    let zero = c64::new(0.0, 0.0);
    let mut a = [[zero; N]; N];
    let mut v = [[zero; N]; N];
    let mut frob = 0.0;
    for i in 0..n {
        v[i][i] = c64::new(1.0, 0.0);
        for j in 0..n {
            // The Hermitian part, as heig_desc takes it.
            a[i][j] = (m[(i, j)] + m[(j, i)].conj()) * 0.5;
            frob += a[i][j].norm_sqr();
        }
        a[i][i].im = 0.0;
    }
    if !frob.is_finite() {
        return None;
    }
    // Off-diagonal entries below this are rounding of the largest entries.
    let tiny = (f64::EPSILON * 1e-3) * frob.sqrt();
    for _sweep in 0..50 {
        let mut rotated = false;
        for p in 0..n {
            for q in p + 1..n {
                let apq = a[p][q];
                let r = apq.norm();
                if r <= tiny {
                    a[p][q] = zero;
                    a[q][p] = zero;
                    continue;
                }
                rotated = true;
                // A = E B E^H with E_qq = e^{i phi} makes B_pq = r real; then the
                // real rotation of Numerical Recipes' Jacobi zeroes it.
                let e = apq / r; // e^{i phi}
                let (app, aqq) = (a[p][p].re, a[q][q].re);
                let theta = (aqq - app) / (2.0 * r);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                // J = E R: J_pp = c, J_pq = s, J_qp = -s conj(e)... with E_qq = conj(e).
                let jpp = c64::new(c, 0.0);
                let jpq = c64::new(s, 0.0);
                let jqp = -e.conj() * s;
                let jqq = e.conj() * c;
                for row in a.iter_mut().take(n) {
                    let (xp, xq) = (row[p], row[q]);
                    row[p] = xp * jpp + xq * jqp;
                    row[q] = xp * jpq + xq * jqq;
                }
                for k in 0..n {
                    let (xp, xq) = (a[p][k], a[q][k]);
                    a[p][k] = jpp.conj() * xp + jqp.conj() * xq;
                    a[q][k] = jpq.conj() * xp + jqq.conj() * xq;
                }
                a[p][q] = zero;
                a[q][p] = zero;
                a[p][p].im = 0.0;
                a[q][q].im = 0.0;
                for row in v.iter_mut().take(n) {
                    let (xp, xq) = (row[p], row[q]);
                    row[p] = xp * jpp + xq * jqp;
                    row[q] = xp * jpq + xq * jqq;
                }
            }
        }
        if !rotated {
            let mut order: [usize; N] = std::array::from_fn(|i| i);
            order[..n].sort_by(|&i, &j| a[j][j].re.total_cmp(&a[i][i].re));
            let vals = order[..n].iter().map(|&i| a[i][i].re).collect();
            let vecs = Mat::from_fn(n, n, |i, j| v[i][order[j]]);
            return Some((vals, vecs));
        }
    }
    None
}

#[cfg(test)]
mod jacobi_tests {
    use super::*;

    /// A Hermitian matrix with entries from a fixed linear congruential sequence,
    /// its eigenvalues spread over `spread` decades.
    fn hermitian(n: usize, seed: u64, spread: f64) -> Mat<c64> {
        let mut x = seed;
        let mut next = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let g = Mat::from_fn(n, n, |_, _| c64::new(next(), next()));
        let d = Mat::from_fn(n, n, |i, j| {
            if i == j {
                c64::new(
                    10f64.powf(spread * i as f64 / n as f64) * next().signum(),
                    0.0,
                )
            } else {
                c64::new(0.0, 0.0)
            }
        });
        congruence(&d, &g)
    }

    #[test]
    fn jacobi_agrees_with_faer_and_has_small_residuals() {
        for n in 1..=JACOBI_MAX {
            for seed in 0..20u64 {
                let spread = (seed % 4) as f64 * 3.0;
                let m = hermitian(n, seed + 100 * n as u64, spread);
                let (lj, uj) = jacobi_eig_desc(&m).expect("jacobi");
                let (lf, _) = heig_desc(&m).expect("faer");
                let norm = lf.iter().map(|l| l.abs()).fold(0.0, f64::max);
                for (a, b) in lj.iter().zip(&lf) {
                    assert!(
                        (a - b).abs() <= 1e-13 * norm,
                        "n {n} seed {seed}: {lj:?} vs {lf:?}"
                    );
                }
                // M u = lambda u and U^H U = I, independently of faer.
                for k in 0..n {
                    let u = col(&uj, k);
                    let mu = matvec(&m, &u);
                    let r: f64 = (0..n).map(|i| (mu[i] - u[i] * lj[k]).norm_sqr()).sum();
                    assert!(r.sqrt() <= 1e-13 * norm, "n {n} seed {seed} residual {r}");
                    for l in 0..n {
                        let d: c64 = (0..n).map(|i| uj[(i, k)].conj() * uj[(i, l)]).sum();
                        let want = if k == l { 1.0 } else { 0.0 };
                        assert!((d - want).norm() <= 1e-14, "n {n} orthonormality {d}");
                    }
                }
            }
        }
    }

    #[test]
    fn jacobi_on_repeated_and_diagonal_matrices() {
        // A repeated eigenvalue (2, 2, -1) in a rotated basis, and a diagonal matrix.
        let g = hermitian(3, 7, 0.0);
        let (_, q) = heig_desc(&g).expect("basis");
        let d = Mat::from_fn(3, 3, |i, j| {
            c64::new(
                if i != j {
                    0.0
                } else if i < 2 {
                    2.0
                } else {
                    -1.0
                },
                0.0,
            )
        });
        let qh = Mat::from_fn(3, 3, |i, j| q[(j, i)].conj());
        let m = congruence(&d, &qh);
        let (l, _) = jacobi_eig_desc(&m).expect("jacobi");
        for (a, b) in l.iter().zip([2.0, 2.0, -1.0]) {
            assert!((a - b).abs() <= 1e-14, "{l:?}");
        }
        let (l, u) = jacobi_eig_desc(&d).expect("jacobi");
        assert_eq!(l, vec![2.0, 2.0, -1.0]);
        assert_eq!(u[(2, 2)], c64::new(1.0, 0.0));
    }
}
