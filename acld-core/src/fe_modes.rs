//! Natural and damped modes of the finite elements, on the banded matrices.
//!
//! - Undamped (MODEL.md section 6): mode `i` is the fixed point
//!   `omega^2 = lambda_i(K_e + sum_k G_k'(omega) K_G^k, M)`. At each iterate,
//!   `lambda_i` is found by bisection on Sylvester's inertia: the number of
//!   negative pivots of `K - sigma M = L D L^T` (the skyline of
//!   [`crate::fe_frequency`]) is the number of eigenvalues below `sigma`; so the
//!   `i`-th eigenvalue is found by its index, as the dense solver does, at
//!   `O(n b^2)` per count. The shape at the fixed point is then two steps of
//!   inverse iteration (the pivoting band LU). Axial modes (flexural share of
//!   the kinetic energy below 1/2) are skipped, as in
//!   [`crate::Model::natural_frequencies`].
//! - Damped (as [`crate::damped`] for the assumed modes): for each flexural
//!   mode, the complex fixed point `omega_r = sqrt(Re lambda(omega_r))` of
//!   `(K_e + sum_k G_k(omega_r) K_G^k + j eta_b K_b) phi = lambda M phi`, each
//!   iterate polished by Rayleigh-quotient iteration on the complex-symmetric
//!   pencil from the previous iterate's shape (the mode is tracked by its
//!   shape, starting from the undamped one), with the modal-strain-energy
//!   estimate of the loss factor beside it.

use crate::damped::DampedMode;
use crate::error::{AcldError, Result};
use crate::fe::{band_solve, FiniteElements};
use crate::natural::FIXED_POINT_TOL;
use num_complex::Complex64 as c64;
use std::f64::consts::PI;

const MAX_ITER: usize = 200;

/// The fixed point is accepted above [`FIXED_POINT_TOL`] once its relative
/// change is below this and has stopped falling for [`STALL_ITER`] iterations:
/// on fine meshes the eigenvalue itself is known only to the round-off of the
/// assembled matrices, which grows with the element count `n` (as `n^4` or
/// faster; the same at orders 3, 5 and 8) relative for the lowest modes (measured
/// 3.4e-10 at 320 cubic elements on the layerwise cantilever, where the iteration
/// then wanders at that level; 2.2e-7 at 500, the cap [`crate::fe::MAX_ELEMENTS`]).
const STALL_TOL: f64 = 1e-7;
/// Iterations without a new smallest change that mark a stall.
const STALL_ITER: usize = 8;

/// Whether a fixed-point iteration has converged: below `FIXED_POINT_TOL`, or
/// stalled at its round-off below `STALL_TOL` (`best`: smallest change so far and
/// the iteration it was reached at).
fn settled(change: f64, it: usize, best: &mut (f64, usize)) -> bool {
    if change < best.0 {
        *best = (change, it);
    }
    change < FIXED_POINT_TOL || (best.0 < STALL_TOL && it >= best.1 + STALL_ITER)
}
/// Rayleigh-quotient steps per damped fixed-point iterate.
const RQI_STEPS: usize = 3;

/// One undamped mode of the finite elements.
#[derive(Clone, Debug, PartialEq)]
pub struct FeMode {
    /// Natural frequency (Hz).
    pub freq_hz: f64,
    /// Share of the kinetic energy in the `w` dofs (0..1).
    pub flexural_share: f64,
    /// Fixed-point iterations used.
    pub iterations: usize,
    /// Index of the eigenvalue in the ascending spectrum of the real pencil.
    pub index: usize,
    /// The M-normalized shape at the mode's own frequency (one value per dof).
    pub shape: Vec<f64>,
}

impl FiniteElements {
    /// The first `count` flexural natural modes (frequencies, shapes), each the
    /// fixed point of its own eigenvalue to [`FIXED_POINT_TOL`], by inertia
    /// bisection on the banded matrices (see the [module docs](crate::fe_modes)).
    ///
    /// Errors: [`AcldError::NoConvergence`] if a fixed point is not reached in
    /// 200 iterations or the spectrum cannot be bracketed.
    pub fn natural_modes(&self, count: usize) -> Result<Vec<FeMode>> {
        let n = self.n_dof();
        let mut out = Vec::with_capacity(count);
        let mut omega = 2.0 * PI * 10.0;
        let mut z = vec![c64::new(0.0, 0.0); self.skyline().len()];
        for i in 0..n {
            if out.len() == count {
                break;
            }
            let mut change = f64::INFINITY;
            let mut it = 0;
            let mut lambda = omega * omega;
            let mut best = (f64::INFINITY, 0);
            let mut done = false;
            while it < MAX_ITER && !done {
                let g = self.storage_moduli(omega);
                lambda = self.eigenvalue_by_index(&g, i, lambda, &mut z)?;
                let next = lambda.sqrt();
                change = (next - omega).abs() / next.max(f64::MIN_POSITIVE);
                omega = next;
                it += 1;
                done = settled(change, it, &mut best);
            }
            if !done || !omega.is_finite() {
                return Err(AcldError::NoConvergence {
                    what: format!(
                        "finite-element natural-frequency fixed point of mode {} (inertia bisection)",
                        i + 1
                    ),
                    iterations: it,
                    residual: change,
                });
            }
            let g = self.storage_moduli(omega);
            let shape = self.real_shape(&g, lambda);
            let share = self.flexural_share(&shape);
            if share >= 0.5 {
                out.push(FeMode {
                    freq_hz: omega / (2.0 * PI),
                    flexural_share: share,
                    iterations: it,
                    index: i,
                    shape,
                });
            }
        }
        Ok(out)
    }

    /// The first `count` damped flexural modes of the passive system (`V = 0`),
    /// sorted by damped frequency, with the modal loss factor `Im lambda / Re lambda`
    /// and the modal-strain-energy estimate (see the [module docs](crate::fe_modes));
    /// the finite-element counterpart of [`crate::Model::damped_modes`].
    ///
    /// Errors: [`AcldError::NoConvergence`] if a fixed point is not reached in 200
    /// iterations, `Re lambda` is not positive and finite, or the tracked shape
    /// loses its overlap with the undamped mode.
    pub fn damped_modes(&self, count: usize) -> Result<Vec<DampedMode>> {
        let mut out = Vec::with_capacity(count);
        for mode in self.natural_modes(count)? {
            let omega_n = 2.0 * PI * mode.freq_hz;
            let mse = self.mse_loss_factor(omega_n, &mode.shape);
            let phi0: Vec<c64> = mode.shape.iter().map(|v| c64::new(*v, 0.0)).collect();
            let mut x = phi0.clone();
            let mut lambda = c64::new(omega_n * omega_n, 0.0);
            let mut omega = omega_n;
            let mut change = f64::INFINITY;
            let mut it = 0;
            let mut best = (f64::INFINITY, 0);
            let mut done = false;
            while it < MAX_ITER && !done {
                it += 1;
                let g: Vec<c64> = self.moduli_at(omega);
                for _ in 0..RQI_STEPS {
                    let Some(next) = self.rqi_step(&g, lambda, &x) else {
                        break;
                    };
                    x = next;
                    let cand = self.complex_quotient(&g, &x);
                    if !(cand.re.is_finite() && cand.im.is_finite()) {
                        break;
                    }
                    lambda = cand;
                }
                if !(lambda.re > 0.0 && lambda.re.is_finite() && lambda.im.is_finite()) {
                    return Err(AcldError::NoConvergence {
                        what: format!(
                            "finite-element damped mode from eigenvalue {}: Re lambda = {} is not positive",
                            mode.index + 1,
                            lambda.re
                        ),
                        iterations: it,
                        residual: change,
                    });
                }
                let next = lambda.re.sqrt();
                change = (next - omega).abs() / next;
                omega = next;
                done = settled(change, it, &mut best);
            }
            let overlap = self.mass_overlap(&phi0, &x);
            if !done || overlap < 0.5 {
                return Err(AcldError::NoConvergence {
                    what: format!(
                        "finite-element damped-mode fixed point from eigenvalue {} (Rayleigh-quotient iteration from the undamped shape at {} Hz, overlap {overlap:.3})",
                        mode.index + 1,
                        mode.freq_hz
                    ),
                    iterations: it,
                    residual: change,
                });
            }
            out.push(DampedMode {
                freq_hz: lambda.re.sqrt() / (2.0 * PI),
                loss_factor: lambda.im / lambda.re,
                mse_loss_factor: mse,
                iterations: it,
            });
        }
        out.sort_by(|a, b| a.freq_hz.total_cmp(&b.freq_hz));
        Ok(out)
    }

    /// `G_k'(omega)` as real moduli.
    fn storage_moduli(&self, omega: f64) -> Vec<c64> {
        self.moduli_at(omega)
            .into_iter()
            .map(|g| c64::new(g.re, 0.0))
            .collect()
    }

    /// The number of eigenvalues of `(K_e + sum G' K_G, M)` below `sigma`.
    fn count_below(&self, g: &[c64], sigma: f64, z: &mut [c64]) -> usize {
        let sky = self.skyline();
        let z_max = sky.assemble(sigma.max(0.0).sqrt(), 0.0, g, z);
        let mut inv = vec![c64::new(0.0, 0.0); self.n_dof()];
        sky.factor(z, z_max, &mut inv);
        sky.diagonal(z).filter(|d| d.re < 0.0).count()
    }

    /// `lambda_i` (index from 0) by bracketing from `guess` within a factor 2 and
    /// bisection to 1e-14.
    fn eigenvalue_by_index(&self, g: &[c64], i: usize, guess: f64, z: &mut [c64]) -> Result<f64> {
        let fail = |tries| AcldError::NoConvergence {
            what: format!(
                "bracketing eigenvalue {} of the finite elements by inertia",
                i + 1
            ),
            iterations: tries,
            residual: f64::NAN,
        };
        let mut hi = guess.max(1.0);
        let mut tries = 0;
        while self.count_below(g, hi, z) <= i {
            hi *= 2.0;
            tries += 1;
            if tries > 400 || !hi.is_finite() {
                return Err(fail(tries));
            }
        }
        let mut lo = 0.5 * hi;
        while self.count_below(g, lo, z) > i {
            hi = lo;
            lo *= 0.5;
            tries += 1;
            if tries > 400 || lo == 0.0 {
                return Err(fail(tries));
            }
        }
        while hi - lo > 1e-14 * hi {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if self.count_below(g, mid, z) > i {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Ok(0.5 * (lo + hi))
    }

    /// The M-normalized real eigenvector at `lambda` by two steps of inverse iteration.
    fn real_shape(&self, g: &[c64], lambda: f64) -> Vec<f64> {
        let n = self.n_dof();
        let mut x: Vec<c64> = (0..n)
            .map(|i| c64::new(1.0 + 0.1 * (i % 7) as f64, 0.0))
            .collect();
        let shift = c64::new(lambda * (1.0 + 1e-9), 0.0);
        for _ in 0..2 {
            if let Some(next) = self.shifted_solve(g, 0.0, shift, &self.mass_times(&x)) {
                x = next;
            }
            let s = self.mass_form(&x).re.abs().sqrt();
            for v in &mut x {
                *v /= s;
            }
        }
        let mut phi: Vec<f64> = x.iter().map(|v| v.re).collect();
        // A sign convention: the largest entry positive.
        let big = phi
            .iter()
            .copied()
            .fold(0.0f64, |a, v| if v.abs() > a.abs() { v } else { a });
        if big < 0.0 {
            for v in &mut phi {
                *v = -*v;
            }
        }
        phi
    }

    /// `(K_e + sum G_k K_G^k + j eta_b K_b - shift M)^{-1} r`, by the pivoting band
    /// LU; `None` if it is singular to round-off.
    fn shifted_solve(&self, g: &[c64], eta_b: f64, shift: c64, r: &[c64]) -> Option<Vec<c64>> {
        let (n, half) = (self.n_dof(), self.half_bandwidth());
        let w = 3 * half + 1;
        let mut z = vec![c64::new(0.0, 0.0); n * w];
        for i in 0..n {
            for j in i.saturating_sub(half)..(i + half + 1).min(n) {
                let mut v = c64::new(self.stiffness.get(i, j), eta_b * self.bending.get(i, j))
                    - shift * self.mass.get(i, j);
                for (kg, gk) in self.shear.iter().zip(g) {
                    v += gk * kg.get(i, j);
                }
                z[i * w + j + half - i] = v;
            }
        }
        let mut x = r.to_vec();
        let (lo, hi) = band_solve(&mut z, n, half, &mut x, 1, &mut vec![0; n]);
        (lo > 0.0 && x.iter().all(|v| v.re.is_finite() && v.im.is_finite()) && hi.is_finite())
            .then_some(x)
    }

    /// One Rayleigh-quotient step from `x` at `lambda`: `(K - lambda M)^{-1} M x`, scaled.
    fn rqi_step(&self, g: &[c64], lambda: c64, x: &[c64]) -> Option<Vec<c64>> {
        let eta_b = self.layout().beam().loss_factor;
        let mut y = self.shifted_solve(g, eta_b, lambda, &self.mass_times(x))?;
        let s = y.iter().map(|v| v.norm()).fold(0.0, f64::max);
        if !(s.is_finite() && s > 0.0) {
            return None;
        }
        for v in &mut y {
            *v /= s;
        }
        Some(y)
    }

    /// `x^T K x / x^T M x` (unconjugated) with `K = K_e + sum G_k K_G^k + j eta_b K_b`.
    fn complex_quotient(&self, g: &[c64], x: &[c64]) -> c64 {
        let eta_b = self.layout().beam().loss_factor;
        let mut num = unconjugated(&self.stiffness, x)
            + c64::new(0.0, eta_b) * unconjugated(&self.bending, x);
        for (kg, gk) in self.shear.iter().zip(g) {
            num += gk * unconjugated(kg, x);
        }
        num / unconjugated(&self.mass, x)
    }

    /// `|x^H M y| / sqrt(x^H M x y^H M y)`.
    fn mass_overlap(&self, x: &[c64], y: &[c64]) -> f64 {
        let xy = self.mass.bilinear(x, y).norm();
        xy / (self.mass.form(x) * self.mass.form(y)).sqrt()
    }

    fn mass_times(&self, x: &[c64]) -> Vec<c64> {
        let (n, half) = (self.n_dof(), self.half_bandwidth());
        (0..n)
            .map(|i| {
                (i.saturating_sub(half)..(i + half + 1).min(n))
                    .map(|j| self.mass.get(i, j) * x[j])
                    .sum()
            })
            .collect()
    }

    fn mass_form(&self, x: &[c64]) -> c64 {
        unconjugated(&self.mass, x)
    }

    /// The share of `phi^T M phi` in the `w` dofs.
    fn flexural_share(&self, phi: &[f64]) -> f64 {
        let n = self.n_dof();
        let mut is_w = vec![false; n];
        for el in self.elements() {
            for d in el.w_dofs() {
                is_w[d] = true;
            }
        }
        let half = self.half_bandwidth();
        let (mut flex, mut total) = (0.0, 0.0);
        for i in 0..n {
            for j in i.saturating_sub(half)..(i + half + 1).min(n) {
                let v = phi[i] * self.mass.get(i, j) * phi[j];
                total += v;
                if is_w[i] && is_w[j] {
                    flex += v;
                }
            }
        }
        flex / total
    }

    /// The MSE loss factor of the real mode `phi` at `omega` (as [`crate::damped`]).
    fn mse_loss_factor(&self, omega: f64, phi: &[f64]) -> f64 {
        let x: Vec<c64> = phi.iter().map(|v| c64::new(*v, 0.0)).collect();
        let mut dissipative = self.layout().beam().loss_factor * self.bending.form(&x);
        let mut stored = self.stiffness.form(&x);
        for (kg, g) in self.shear.iter().zip(self.moduli_at(omega)) {
            let e = g.re * kg.form(&x);
            stored += e;
            dissipative += (g.im / g.re) * e;
        }
        dissipative / stored
    }
}

/// `x^T K x` (unconjugated) for a real banded `K`.
fn unconjugated(k: &crate::fe::Band, x: &[c64]) -> c64 {
    let (n, half) = (k.n(), k.half());
    let mut s = c64::new(0.0, 0.0);
    for (i, xi) in x.iter().enumerate().take(n) {
        let lo = i.saturating_sub(half);
        let r: c64 = x[lo..(i + half + 1).min(n)]
            .iter()
            .enumerate()
            .map(|(o, xj)| k.get(i, lo + o) * xj)
            .sum();
        s += xi * r;
    }
    s
}
