//! The loss factor as a smooth function of the `2n` real unknowns, with its
//! analytic gradient and Hessian from Wirtinger calculus (Eqs. 20, 22).
//!
//! With `z = [V_1 .. V_n, 1]`, `N = z^H A z`, `D = z^H B z` and the generalized
//! Rayleigh quotient `r = N / D` (so `eta = r / (2 pi)`, Eq. 20), write
//! `a = A z`, `b = B z` (first `n` rows). Then
//!
//! * `g_i = dr/dV_i* = (a_i - r b_i) / D` — Eq. 22 is `g = 0`;
//! * `H_ij = d^2 r / dV_i* dV_j = (A_ij - r B_ij - conj(g_j) b_i - g_i conj(b_j)) / D`
//!   (Hermitian; Fig. 12's second variation at a critical point);
//! * `C_ij = d^2 r / dV_i* dV_j* = -(g_j b_i + g_i b_j) / D` (complex symmetric; it
//!   vanishes at critical points but not elsewhere).
//!
//! With `V = x + i y`, the real gradient is `[2 Re g, 2 Im g]` and the real Hessian is
//!
//! ```text
//! d2r/dx_i dx_j = 2 Re(H_ij + C_ij)     d2r/dx_i dy_j = 2 Im(C_ij - H_ij)
//! d2r/dy_i dx_j = 2 Im(C_ij + H_ij)     d2r/dy_i dy_j = 2 Re(H_ij - C_ij)
//! ```
//!
//! [`LossFactorObjective`] exposes these and implements argmin's
//! [`CostFunction`], [`Gradient`] and [`Hessian`] for the minimization of `f = -r`.

use argmin::core::{CostFunction, Error, Gradient, Hessian};
use faer::Mat;
use num_complex::Complex64 as c64;

/// The pencil `(A, B)` seen as the objective `f(x) = -z^H A z / z^H B z` of the
/// real unknowns `x = [Re V_1 .. Re V_n, Im V_1 .. Im V_n]`, `z = [V, 1]`
/// (Eqs. 20, 22). Minimizing `f` maximizes the loss factor `eta = -f / (2 pi)`.
#[derive(Clone, Debug)]
pub struct LossFactorObjective {
    a: Mat<c64>,
    b: Mat<c64>,
    n: usize,
}

/// Wirtinger derivatives of `r` at one point (see the module docs).
#[derive(Clone, Debug)]
pub struct Wirtinger {
    /// `r = z^H A z / z^H B z`.
    pub r: f64,
    /// `D = z^H B z`.
    pub den: f64,
    /// `g_i = dr / dV_i*` (Eq. 22 up to the factor `2 pi`).
    pub g: Vec<c64>,
    /// `H_ij = d^2 r / dV_i* dV_j` (Hermitian).
    pub h: Vec<Vec<c64>>,
    /// `C_ij = d^2 r / dV_i* dV_j*` (complex symmetric).
    pub c: Vec<Vec<c64>>,
}

impl LossFactorObjective {
    /// Wraps the pencil. `A` and `B` must be square of the same size `n + 1 >= 2`;
    /// they are used as given (Hermitian is assumed, only `z^H M z` is evaluated).
    ///
    /// # Panics
    /// If the shapes disagree or `n = 0`.
    pub fn new(a: Mat<c64>, b: Mat<c64>) -> Self {
        let m = a.nrows();
        assert!(m >= 2, "need at least one patch");
        assert!(
            a.ncols() == m && b.nrows() == m && b.ncols() == m,
            "A and B must be square of the same size"
        );
        Self { a, b, n: m - 1 }
    }

    /// Number of patches `n` (the objective has `2n` real unknowns).
    pub fn n_patches(&self) -> usize {
        self.n
    }

    /// The dissipation form `A` in use.
    pub fn dissipation(&self) -> &Mat<c64> {
        &self.a
    }

    /// The reference form `B` in use.
    pub fn reference(&self) -> &Mat<c64> {
        &self.b
    }

    /// `V_k = x_k + i x_{n+k}`.
    pub fn voltages(&self, x: &[f64]) -> Vec<c64> {
        assert_eq!(x.len(), 2 * self.n, "2n real unknowns");
        (0..self.n).map(|k| c64::new(x[k], x[self.n + k])).collect()
    }

    /// `x = [Re V, Im V]`, the inverse of [`voltages`](Self::voltages).
    pub fn params(voltages: &[c64]) -> Vec<f64> {
        voltages
            .iter()
            .map(|v| v.re)
            .chain(voltages.iter().map(|v| v.im))
            .collect()
    }

    fn z_of(&self, x: &[f64]) -> Vec<c64> {
        let mut z = self.voltages(x);
        z.push(c64::new(1.0, 0.0));
        z
    }

    fn mul(m: &Mat<c64>, z: &[c64]) -> Vec<c64> {
        (0..z.len())
            .map(|i| (0..z.len()).map(|j| m[(i, j)] * z[j]).sum())
            .collect()
    }

    fn form(z: &[c64], mz: &[c64]) -> f64 {
        z.iter().zip(mz).map(|(zi, mi)| (zi.conj() * mi).re).sum()
    }

    /// The generalized Rayleigh quotient `r = z^H A z / z^H B z = 2 pi eta` (Eq. 20).
    /// `NaN` when `z^H B z <= 0`.
    pub fn rayleigh(&self, x: &[f64]) -> f64 {
        let z = self.z_of(x);
        let d = Self::form(&z, &Self::mul(&self.b, &z));
        if d > 0.0 {
            Self::form(&z, &Self::mul(&self.a, &z)) / d
        } else {
            f64::NAN
        }
    }

    /// `r`, `D`, and the Wirtinger gradient `g = dr/dV*` only (no second derivatives).
    fn first_order(&self, x: &[f64]) -> (f64, f64, Vec<c64>, Vec<c64>) {
        let z = self.z_of(x);
        let az = Self::mul(&self.a, &z);
        let bz = Self::mul(&self.b, &z);
        let den = Self::form(&z, &bz);
        let r = Self::form(&z, &az) / den;
        let g = (0..self.n).map(|i| (az[i] - bz[i] * r) / den).collect();
        (r, den, g, bz)
    }

    /// All Wirtinger derivatives of `r` up to second order at `x` (module docs;
    /// `g = 0` is Eq. 22, `H` at a critical point is Fig. 12's second variation).
    pub fn wirtinger(&self, x: &[f64]) -> Wirtinger {
        let n = self.n;
        let (r, den, g, bz) = self.first_order(x);
        let h = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        (self.a[(i, j)]
                            - self.b[(i, j)] * r
                            - g[j].conj() * bz[i]
                            - g[i] * bz[j].conj())
                            / den
                    })
                    .collect()
            })
            .collect();
        let c = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| -(g[j] * bz[i] + g[i] * bz[j]) / den)
                    .collect()
            })
            .collect();
        Wirtinger { r, den, g, h, c }
    }

    /// Real gradient of `r`: `dr/dx_k = 2 Re g_k`, `dr/dy_k = 2 Im g_k` (Eq. 22).
    pub fn rayleigh_gradient(&self, x: &[f64]) -> Vec<f64> {
        let (_, _, g, _) = self.first_order(x);
        g.iter()
            .map(|gk| 2.0 * gk.re)
            .chain(g.iter().map(|gk| 2.0 * gk.im))
            .collect()
    }

    /// Real `2n x 2n` Hessian of `r`, from `H` and `C` (module docs), row-major.
    pub fn rayleigh_hessian(&self, x: &[f64]) -> Vec<Vec<f64>> {
        let n = self.n;
        let w = self.wirtinger(x);
        let mut out = vec![vec![0.0; 2 * n]; 2 * n];
        for i in 0..n {
            for j in 0..n {
                let (h, c) = (w.h[i][j], w.c[i][j]);
                out[i][j] = 2.0 * (h + c).re;
                out[i][n + j] = 2.0 * (c - h).im;
                out[n + i][j] = 2.0 * (c + h).im;
                out[n + i][n + j] = 2.0 * (h - c).re;
            }
        }
        out
    }
}

impl CostFunction for LossFactorObjective {
    type Param = Vec<f64>;
    type Output = f64;

    /// `f = -r` (`+inf` where `z^H B z <= 0`, which a trust region rejects).
    fn cost(&self, x: &Self::Param) -> Result<f64, Error> {
        let r = self.rayleigh(x);
        Ok(if r.is_finite() { -r } else { f64::INFINITY })
    }
}

impl Gradient for LossFactorObjective {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;

    /// `grad f = -[2 Re dr/dV*, 2 Im dr/dV*]`.
    fn gradient(&self, x: &Self::Param) -> Result<Vec<f64>, Error> {
        let g: Vec<f64> = self.rayleigh_gradient(x).iter().map(|v| -v).collect();
        if g.iter().all(|v| v.is_finite()) {
            Ok(g)
        } else {
            Err(Error::msg("non-finite gradient (z^H B z <= 0?)"))
        }
    }
}

impl Hessian for LossFactorObjective {
    type Param = Vec<f64>;
    type Hessian = Vec<Vec<f64>>;

    /// `hess f = -hess r`.
    fn hessian(&self, x: &Self::Param) -> Result<Vec<Vec<f64>>, Error> {
        let mut h = self.rayleigh_hessian(x);
        for row in &mut h {
            for v in row.iter_mut() {
                *v = -*v;
            }
        }
        if h.iter().flatten().all(|v| v.is_finite()) {
            Ok(h)
        } else {
            Err(Error::msg("non-finite Hessian (z^H B z <= 0?)"))
        }
    }
}
