//! Damped modes of the passive system (`V = 0`): the complex, frequency-dependent
//! eigenproblem
//!
//! ```text
//! (K_e + sum_k G_k(omega_r) K_G^k + j eta_b K_b) phi = lambda M phi,
//! lambda = omega_r^2 (1 + j eta_r),   omega_r = sqrt(Re lambda),
//! ```
//!
//! solved mode by mode as a fixed point in `omega_r` (to
//! [`crate::natural::FIXED_POINT_TOL`]), with the modal-strain-energy (MSE)
//! estimate of the loss factor beside it.
//!
//! Method, for each flexural mode `i` of [`Model::natural_frequencies`] (same
//! modes, same order, same flexural-share filter):
//!
//! 1. the undamped self-consistent natural frequency `omega_n` and the real
//!    M-normalized mode `phi` of `K = K_e + sum_k G_k'(omega_n) K_G^k` give the MSE
//!    estimate `eta_mse = (sum_k eta_k G_k' phi^T K_G^k phi + eta_b phi^T K_b phi) / phi^T K phi`,
//!    with `eta_k = G_k''/G_k'` at `omega_n`;
//! 2. starting from `omega_n` and `phi`, each iterate solves the complex standard
//!    problem `L^-1 K(omega) L^-T y = lambda y` (`M = L L^T`) densely and keeps the
//!    eigenvector of largest overlap `|y_prev^H y| / (|y_prev| |y|)` with the previous
//!    iterate's (the M-inner product of the mode shapes): the mode is tracked by its
//!    shape, not its index, so a heavily damped mode cannot swap with a neighbour;
//! 3. the chosen eigenvalue is polished by Rayleigh-quotient iteration on the
//!    original complex-symmetric pencil (`lambda = phi^T K phi / phi^T M phi`,
//!    unconjugated, stationary for complex-symmetric matrices): the dense
//!    eigensolver's absolute error is `eps` times the largest (axial) eigenvalue,
//!    the polished one is `eps` times the mode's own;
//! 4. `omega <- sqrt(Re lambda)` until the relative change is below the tolerance.
//!
//! The rigid axial amplitudes `C_k` and the constraining layer's own axial modes
//! are excluded, as in [`Model::natural_frequencies`], by the flexural share of the
//! undamped mode's kinetic energy (`>= 1/2`). The modes returned are sorted by
//! damped frequency.

use crate::assembly::{symmetrize, Model};
use crate::error::{AcldError, Result};
use crate::natural::{quad, FIXED_POINT_TOL};
use faer::linalg::solvers::Solve;
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::{Mat, Par, Side};
use num_complex::Complex64 as c64;
use serde::Serialize;
use std::f64::consts::PI;

const MAX_ITER: usize = 200;
/// Rayleigh-quotient polishing steps per iterate.
const POLISH_STEPS: usize = 2;

/// One damped mode of the passive treated beam.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DampedMode {
    /// Damped natural frequency `f_r = sqrt(Re lambda) / (2 pi)` (Hz).
    pub freq_hz: f64,
    /// Modal loss factor `eta_r = Im lambda / Re lambda` of the complex eigenvalue.
    pub loss_factor: f64,
    /// Modal-strain-energy estimate of the loss factor, from the undamped mode at
    /// its self-consistent natural frequency.
    pub mse_loss_factor: f64,
    /// Fixed-point iterations of the complex eigenproblem.
    pub iterations: usize,
}

/// `M = L L^T`, computed once per call.
struct Pencil<'a> {
    model: &'a Model,
    l: Mat<f64>,
}

impl<'a> Pencil<'a> {
    fn new(model: &'a Model) -> Result<Self> {
        let llt = model
            .mass()
            .llt(Side::Lower)
            .map_err(|_| AcldError::NoConvergence {
                what: "damped modes: Cholesky factorization of the mass matrix (not positive definite)"
                    .into(),
                iterations: 0,
                residual: f64::NAN,
            })?;
        Ok(Pencil {
            model,
            l: llt.L().to_owned(),
        })
    }

    /// Real and imaginary parts of `K(omega) = K_e + sum_k G_k K_G^k + j eta_b K_b`.
    fn stiffness(&self, omega: f64) -> (Mat<f64>, Mat<f64>) {
        let m = self.model;
        let n = m.n_modal_dof();
        let mut kr = m.stiffness().clone();
        let eta_b = m.host_loss_factor();
        let mut ki = Mat::from_fn(n, n, |i, j| eta_b * m.bending()[(i, j)]);
        for (kg, g) in m.shear().iter().zip(m.moduli_at(omega)) {
            for j in 0..n {
                for i in 0..n {
                    let v = kg[(i, j)];
                    if v != 0.0 {
                        kr[(i, j)] += g.re * v;
                        ki[(i, j)] += g.im * v;
                    }
                }
            }
        }
        (kr, ki)
    }

    /// `L^-1 A L^-T`, made exactly symmetric.
    fn congruence(&self, mut a: Mat<f64>) -> Mat<f64> {
        let l = self.l.as_ref();
        solve_lower_triangular_in_place(l, a.as_mut(), Par::Seq);
        let mut c = a.transpose().to_owned();
        solve_lower_triangular_in_place(l, c.as_mut(), Par::Seq);
        symmetrize(&mut c);
        c
    }

    /// Complex eigenpairs of `L^-1 K(omega) L^-T` (eigenvectors in the `y = L^T phi` coordinates).
    fn damped(&self, omega: f64, kr: Mat<f64>, ki: Mat<f64>) -> Result<(Vec<c64>, Mat<c64>)> {
        let (cr, ci) = (self.congruence(kr), self.congruence(ki));
        let n = cr.nrows();
        let c = Mat::from_fn(n, n, |i, j| c64::new(cr[(i, j)], ci[(i, j)]));
        let evd = c.eigen().map_err(|_| AcldError::NoConvergence {
            what: format!(
                "damped modes: complex eigen-decomposition of L^-1 K L^-T at {} Hz",
                omega / (2.0 * PI)
            ),
            iterations: 0,
            residual: f64::NAN,
        })?;
        let vals = (0..n).map(|i| evd.S()[i]).collect();
        Ok((vals, evd.U().to_owned()))
    }

    /// `phi = L^-T y`.
    fn to_shape(&self, y: &[c64]) -> Vec<c64> {
        let n = y.len();
        let mut re = Mat::from_fn(n, 2, |i, j| if j == 0 { y[i].re } else { y[i].im });
        solve_upper_triangular_in_place(self.l.transpose(), re.as_mut(), Par::Seq);
        (0..n).map(|i| c64::new(re[(i, 0)], re[(i, 1)])).collect()
    }

    /// Rayleigh-quotient iteration on the complex-symmetric pencil `(K, M)` from
    /// `(lambda, phi)`. Returns the polished eigenvalue, or `lambda` unchanged if a
    /// step fails to produce finite numbers.
    fn polish(&self, kr: &Mat<f64>, ki: &Mat<f64>, lambda: c64, phi: &[c64]) -> c64 {
        let m = self.model.mass();
        let n = phi.len();
        let k = Mat::from_fn(n, n, |i, j| c64::new(kr[(i, j)], ki[(i, j)]));
        let mut lam = lambda;
        let mut x: Vec<c64> = phi.to_vec();
        for _ in 0..POLISH_STEPS {
            let a = Mat::from_fn(n, n, |i, j| k[(i, j)] - lam * m[(i, j)]);
            let rhs = Mat::from_fn(n, 1, |i, _| (0..n).map(|j| x[j] * m[(i, j)]).sum::<c64>());
            let sol = a.partial_piv_lu().solve(&rhs);
            let scale = (0..n).map(|i| sol[(i, 0)].norm()).fold(0.0, f64::max);
            if !(scale.is_finite() && scale > 0.0) {
                break;
            }
            let next: Vec<c64> = (0..n).map(|i| sol[(i, 0)] / scale).collect();
            let num = bilinear_c(&k, &next);
            let den = bilinear_r(m, &next);
            let cand = num / den;
            if !(cand.re.is_finite() && cand.im.is_finite()) {
                break;
            }
            lam = cand;
            x = next;
        }
        lam
    }
}

/// `x^T K x` (unconjugated).
fn bilinear_c(k: &Mat<c64>, x: &[c64]) -> c64 {
    let n = x.len();
    let mut s = c64::new(0.0, 0.0);
    for j in 0..n {
        let mut acc = c64::new(0.0, 0.0);
        for i in 0..n {
            acc += x[i] * k[(i, j)];
        }
        s += acc * x[j];
    }
    s
}

/// `x^T M x` (unconjugated) for real `M`.
fn bilinear_r(m: &Mat<f64>, x: &[c64]) -> c64 {
    let n = x.len();
    let mut s = c64::new(0.0, 0.0);
    for j in 0..n {
        let mut acc = c64::new(0.0, 0.0);
        for i in 0..n {
            acc += x[i] * m[(i, j)];
        }
        s += acc * x[j];
    }
    s
}

impl Model {
    /// The first `count` damped flexural modes of the passive system, sorted by
    /// damped frequency: each the fixed point `omega_r = sqrt(Re lambda(omega_r))`
    /// of its own complex eigenvalue (see the [module docs](crate::damped)), with
    /// its modal loss factor `Im lambda / Re lambda` and the modal-strain-energy
    /// estimate. The modes are those of [`Model::natural_frequencies`] (fewer than
    /// `count` if the model has fewer flexural modes).
    ///
    /// Errors: [`AcldError::NoConvergence`] if a factorization or eigensolver fails,
    /// if `Re lambda` is not positive and finite, or if a fixed point is not
    /// reached in 200 iterations.
    ///
    /// With `method = "elements"`, those of the finite elements
    /// ([`crate::fe::FiniteElements::damped_modes`]).
    pub fn damped_modes(&self, count: usize) -> Result<Vec<DampedMode>> {
        if let Some(fe) = self.elements() {
            return fe.damped_modes(count);
        }
        let n = self.n_modal_dof();
        let pencil = Pencil::new(self)?;
        let mut out = Vec::with_capacity(count);
        // 1. The undamped fixed points and shapes, as for the natural frequencies.
        for undamped in self.flexural_modes(count)? {
            let (i, phi) = (undamped.index, undamped.shape);
            let omega_n = 2.0 * PI * undamped.mode.freq_hz;
            let mse = self.mse_loss_factor(omega_n, &phi);
            // 2-4. The complex fixed point, tracked by shape from the undamped mode.
            let y0: Vec<c64> = (0..n)
                .map(|r| {
                    let s: f64 = (r..n).map(|c| pencil.l[(c, r)] * phi[c]).sum();
                    c64::new(s, 0.0)
                })
                .collect();
            let (lambda, iters) = self.damped_fixed_point(&pencil, i, omega_n, y0)?;
            out.push(DampedMode {
                freq_hz: lambda.re.sqrt() / (2.0 * PI),
                loss_factor: lambda.im / lambda.re,
                mse_loss_factor: mse,
                iterations: iters,
            });
        }
        out.sort_by(|a, b| a.freq_hz.total_cmp(&b.freq_hz));
        Ok(out)
    }

    /// The MSE loss factor of the real mode `phi` at `omega`.
    fn mse_loss_factor(&self, omega: f64, phi: &[f64]) -> f64 {
        let n = self.n_modal_dof();
        let mut dissipative = self.host_loss_factor() * quad(self.bending(), phi, n);
        let mut stored = quad(self.stiffness(), phi, n);
        for (kg, g) in self.shear().iter().zip(self.moduli_at(omega)) {
            let e = g.re * quad(kg, phi, n);
            stored += e;
            dissipative += (g.im / g.re) * e;
        }
        dissipative / stored
    }

    /// Fixed point of one complex eigenvalue from `omega0`, tracked from the shape
    /// `y` (in `L^T phi` coordinates). Returns `lambda` and the iterations used.
    fn damped_fixed_point(
        &self,
        pencil: &Pencil<'_>,
        index: usize,
        omega0: f64,
        mut y: Vec<c64>,
    ) -> Result<(c64, usize)> {
        let n = self.n_modal_dof();
        let mut omega = omega0;
        let mut change = f64::INFINITY;
        let mut overlap = 1.0;
        for it in 1..=MAX_ITER {
            let (kr, ki) = pencil.stiffness(omega);
            let (vals, vecs) = pencil.damped(omega, kr.clone(), ki.clone())?;
            let ny = norm(&y);
            let (mut best, mut best_ov) = (0, -1.0);
            for j in 0..n {
                let mut dot = c64::new(0.0, 0.0);
                let mut nv = 0.0;
                for r in 0..n {
                    dot += y[r].conj() * vecs[(r, j)];
                    nv += vecs[(r, j)].norm_sqr();
                }
                let ov = dot.norm() / (ny * nv.sqrt());
                if ov > best_ov {
                    best_ov = ov;
                    best = j;
                }
            }
            overlap = best_ov;
            y = (0..n).map(|r| vecs[(r, best)]).collect();
            let shape = pencil.to_shape(&y);
            let lambda = pencil.polish(&kr, &ki, vals[best], &shape);
            if !(lambda.re.is_finite() && lambda.im.is_finite() && lambda.re > 0.0) {
                return Err(AcldError::NoConvergence {
                    what: format!(
                        "damped mode from eigenvalue {}: Re lambda = {} is not positive (overlap tracking, best overlap {best_ov:.3})",
                        index + 1,
                        lambda.re
                    ),
                    iterations: it,
                    residual: change,
                });
            }
            let next = lambda.re.sqrt();
            change = (next - omega).abs() / next;
            omega = next;
            if change < FIXED_POINT_TOL {
                return Ok((lambda, it));
            }
        }
        Err(AcldError::NoConvergence {
            what: format!(
                "damped-mode fixed point omega = sqrt(Re lambda(omega)) from eigenvalue {} (plain iteration from {} Hz, eigenvector-overlap tracking, last overlap {overlap:.3})",
                index + 1,
                omega0 / (2.0 * PI)
            ),
            iterations: MAX_ITER,
            residual: change,
        })
    }
}

fn norm(y: &[c64]) -> f64 {
    y.iter().map(|v| v.norm_sqr()).sum::<f64>().sqrt()
}
