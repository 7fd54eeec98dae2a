//! Natural frequencies: the self-consistent fixed point of `docs/model.md` section 12,
//! `omega^2 = lambda_i(K_e + sum_k G_k'(omega) K_G^k, M)`.

use crate::assembly::{symmetrize, Model};
use crate::error::{AcldError, Result};
use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
use faer::{Mat, Par, Side};
use std::f64::consts::PI;

/// Relative tolerance of the fixed point.
pub const FIXED_POINT_TOL: f64 = 1e-10;
const MAX_ITER: usize = 200;

/// One undamped mode of the treated beam.
#[derive(Clone, Debug, PartialEq)]
pub struct NaturalMode {
    /// Natural frequency (Hz).
    pub freq_hz: f64,
    /// Share of the mode's kinetic energy in the flexural amplitudes (0..1); axial
    /// (constraining-layer) modes have a small share.
    pub flexural_share: f64,
    /// Fixed-point iterations used.
    pub iterations: usize,
}

impl Model {
    /// Real symmetric generalized eigenpairs of `(K_e + sum_k G_k'(omega) K_G^k, M)`:
    /// eigenvalues ascending (rad^2/s^2) and M-normalized eigenvectors as columns.
    pub fn undamped_eigen(&self, omega: f64) -> Result<(Vec<f64>, Mat<f64>)> {
        let n = self.n_modal_dof();
        let mut g_at = vec![crate::c64::new(0.0, 0.0); self.n_patches()];
        self.try_moduli_into(omega, &mut g_at)?;
        let mut k = self.stiffness.clone();
        for (kg, g) in self.shear.iter().zip(g_at) {
            for j in 0..n {
                for i in 0..n {
                    k[(i, j)] += g.re * kg[(i, j)];
                }
            }
        }
        // Through K's Cholesky, `L_K^-1 M L_K^-T y = (1 / lambda) y`: the low modes are
        // that form's largest eigenvalues and keep full relative accuracy, where
        // `L_M^-1 K L_M^-T` loses them to the stiff axial and shear rows at high mode
        // counts (mode 1 of paper-ss came out as 0 Hz at 64/64). If K is not positive
        // definite, M's Cholesky is used instead.
        match k.llt(Side::Lower) {
            Ok(llt) => {
                let l = llt.L();
                let mut c = self.mass.clone();
                solve_lower_triangular_in_place(l, c.as_mut(), Par::Seq);
                let mut c = c.transpose().to_owned();
                solve_lower_triangular_in_place(l, c.as_mut(), Par::Seq);
                symmetrize(&mut c);
                let (mu, u) = symmetric_eigen(&c).ok_or_else(|| AcldError::NoConvergence {
                    what:
                        "symmetric eigen-decomposition of L^-1 M L^-T (implicit QR, residual check)"
                            .into(),
                    iterations: 0,
                    residual: f64::NAN,
                })?;
                // Ascending mu is descending lambda: reverse.
                let vals: Vec<f64> = (0..n).rev().map(|i| 1.0 / mu[i]).collect();
                let mut phi = Mat::<f64>::from_fn(n, n, |r, c| u[(r, n - 1 - c)]);
                faer::linalg::triangular_solve::solve_upper_triangular_in_place(
                    l.transpose(),
                    phi.as_mut(),
                    Par::Seq,
                );
                // M-normalize.
                for c in 0..n {
                    let col: Vec<f64> = (0..n).map(|r| phi[(r, c)]).collect();
                    let inv = 1.0 / quad(&self.mass, &col, n).sqrt();
                    for r in 0..n {
                        phi[(r, c)] *= inv;
                    }
                }
                Ok((vals, phi))
            }
            Err(_) => self.eigen_by_mass(k),
        }
    }

    /// `undamped_eigen` through M's Cholesky, `L^-1 K L^-T`.
    fn eigen_by_mass(&self, mut k: Mat<f64>) -> Result<(Vec<f64>, Mat<f64>)> {
        let n = self.n_dof();
        let llt = self
            .mass
            .llt(Side::Lower)
            .map_err(|_| AcldError::NoConvergence {
                what: "Cholesky factorization of the mass matrix (not positive definite)".into(),
                iterations: 0,
                residual: f64::NAN,
            })?;
        let l = llt.L();
        let k_full = k.clone();
        // C = L^-1 K L^-T.
        solve_lower_triangular_in_place(l, k.as_mut(), Par::Seq);
        let mut c = k.transpose().to_owned();
        solve_lower_triangular_in_place(l, c.as_mut(), Par::Seq);
        symmetrize(&mut c);
        let (vals, y) = symmetric_eigen(&c).ok_or_else(|| AcldError::NoConvergence {
            what: "symmetric eigen-decomposition of L^-1 K L^-T (implicit QR, residual check)"
                .into(),
            iterations: 0,
            residual: f64::NAN,
        })?;
        // phi = L^-T y.
        let mut phi = y;
        faer::linalg::triangular_solve::solve_upper_triangular_in_place(
            l.transpose(),
            phi.as_mut(),
            Par::Seq,
        );
        // Rayleigh quotients on the original pencil: the dense solver's absolute
        // error is eps times the largest (axial) eigenvalue, 1e-7 relative on the
        // first mode at 128 modes, which stalls the fixed point; the quotient's
        // error is the square of the shape's.
        let kphi = &k_full * &phi;
        let mphi = &self.mass * &phi;
        let vals = (0..n)
            .map(|j| {
                let (num, den) = (0..n).fold((0.0, 0.0), |(a, b), r| {
                    (
                        a + phi[(r, j)] * kphi[(r, j)],
                        b + phi[(r, j)] * mphi[(r, j)],
                    )
                });
                let q = num / den;
                if q.is_finite() {
                    q
                } else {
                    vals[j]
                }
            })
            .collect();
        Ok((vals, phi))
    }

    /// The first `count` flexural natural frequencies, each the fixed point of its
    /// own eigenvalue (to [`FIXED_POINT_TOL`]). Modes whose kinetic energy is mostly
    /// axial (flexural share below 1/2) are skipped: they are the constraining
    /// layer's own modes, kHz and above for the paper's patches.
    ///
    /// With `method = "elements"` the finite elements' fixed points
    /// ([`crate::fe::FiniteElements::natural_frequencies`]), which skip the axial
    /// modes by the same rule: their `flexural_share` is reported as 1 and their
    /// `iterations` as 0 (not recorded there).
    pub fn natural_frequencies(&self, count: usize) -> Result<Vec<NaturalMode>> {
        if let Some(fe) = self.elements() {
            return Ok(fe
                .natural_frequencies(count)?
                .into_iter()
                .map(|freq_hz| NaturalMode {
                    freq_hz,
                    flexural_share: 1.0,
                    iterations: 0,
                })
                .collect());
        }
        Ok(self
            .flexural_modes(count)?
            .into_iter()
            .map(|m| m.mode)
            .collect())
    }

    /// [`Model::natural_frequencies`] with each mode's eigenvalue index and its
    /// M-normalized shape at its own frequency (the damped modes start from them).
    pub(crate) fn flexural_modes(&self, count: usize) -> Result<Vec<UndampedMode>> {
        let n = self.n_modal_dof();
        let mut out = Vec::with_capacity(count);
        let mut omega = 2.0 * PI * 10.0;
        for i in 0..n {
            if out.len() == count {
                break;
            }
            let mut iterations = 0;
            let mut change = f64::INFINITY;
            let mut phi_i = Vec::new();
            while iterations < MAX_ITER {
                let (vals, phi) = self.undamped_eigen(omega)?;
                let next = vals[i].max(0.0).sqrt();
                change = (next - omega).abs() / next.max(f64::MIN_POSITIVE);
                omega = next;
                iterations += 1;
                if change < FIXED_POINT_TOL {
                    phi_i = (0..n).map(|r| phi[(r, i)]).collect();
                    break;
                }
            }
            if change >= FIXED_POINT_TOL || !omega.is_finite() {
                return Err(AcldError::NoConvergence {
                    what: format!("natural-frequency fixed point of mode {}", i + 1),
                    iterations,
                    residual: change,
                });
            }
            let total = quad(&self.mass, &phi_i, n);
            let flex = quad(&self.mass, &phi_i, self.n_flexural());
            let share = flex / total;
            if share >= 0.5 {
                out.push(UndampedMode {
                    mode: NaturalMode {
                        freq_hz: omega / (2.0 * PI),
                        flexural_share: share,
                        iterations,
                    },
                    index: i,
                    shape: phi_i,
                });
            }
        }
        Ok(out)
    }
}

/// A flexural mode with its place in the spectrum and its shape.
pub(crate) struct UndampedMode {
    pub(crate) mode: NaturalMode,
    /// Index of its eigenvalue in the ascending spectrum of the real pencil.
    pub(crate) index: usize,
    /// M-normalized shape `phi` at the mode's own frequency.
    pub(crate) shape: Vec<f64>,
}

/// Eigenpairs of the real symmetric `c`: eigenvalues ascending, orthonormal
/// eigenvectors as columns; `None` if the solver fails or a pair's residual
/// `|c y - lambda y|` exceeds `1e-10 |c|_F`.
///
/// By the implicit symmetric QR algorithm (nalgebra), not faer 0.24's
/// `self_adjoint_eigen`: at 129 rows and more (64 assumed modes and up) its divide
/// and conquer returned pairs with relative residual 1 for the assumed modes'
/// pencils (many decoupled axial rows, eigenvalues spread over 1e8), so the first
/// natural frequency came out 0 or wrong; QR is backward stable whatever the
/// spectrum, and the residual check makes a silent failure loud.
pub(crate) fn symmetric_eigen(c: &Mat<f64>) -> Option<(Vec<f64>, Mat<f64>)> {
    let n = c.nrows();
    let a = nalgebra::DMatrix::from_fn(n, n, |i, j| c[(i, j)]);
    let evd = nalgebra::SymmetricEigen::try_new(a, f64::EPSILON, 0)?;
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| evd.eigenvalues[i].total_cmp(&evd.eigenvalues[j]));
    let vals: Vec<f64> = order.iter().map(|&i| evd.eigenvalues[i]).collect();
    let vecs = Mat::from_fn(n, n, |r, k| evd.eigenvectors[(r, order[k])]);
    let scale = (0..n)
        .flat_map(|j| (0..n).map(move |i| (i, j)))
        .map(|(i, j)| c[(i, j)] * c[(i, j)])
        .sum::<f64>()
        .sqrt();
    let cy = c * &vecs;
    for k in 0..n {
        let r = (0..n)
            .map(|i| (cy[(i, k)] - vals[k] * vecs[(i, k)]).powi(2))
            .sum::<f64>()
            .sqrt();
        if r.is_nan() || r > 1e-10 * scale || !vals[k].is_finite() {
            return None;
        }
    }
    Some((vals, vecs))
}

/// `x[..n]^T M[..n, ..n] x[..n]`.
pub(crate) fn quad(m: &Mat<f64>, x: &[f64], n: usize) -> f64 {
    let mut s = 0.0;
    for i in 0..n {
        for j in 0..n {
            s += x[i] * m[(i, j)] * x[j];
        }
    }
    s
}
