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
//! [`Newton`](crate::Newton) runs argmin on a borrowed view of it with a flat
//! (row-major) Hessian, which avoids copying the forms and the `2n + 1`
//! allocations of a `Vec<Vec<f64>>` at every iteration.

use crate::dim::{with_dim, Dim, Dyn};
use argmin::core::{CostFunction, Error, Gradient, Hessian};
use argmin_math::ArgminDot;
use faer::Mat;
use num_complex::Complex64 as c64;
use std::sync::OnceLock;

const ZERO: c64 = c64 { re: 0.0, im: 0.0 };
const ONE: c64 = c64 { re: 1.0, im: 0.0 };
/// Largest `n + 1` whose scratch (`A z`, `B z`, `z`) lives on the stack.
const STACK_M: usize = 16;
/// The stack scratch for one or two patches (zeroing the full one costs more).
const SMALL_M: usize = 3;

/// The pencil `(A, B)` seen as the objective `f(x) = -z^H A z / z^H B z` of the
/// real unknowns `x = [Re V_1 .. Re V_n, Im V_1 .. Im V_n]`, `z = [V, 1]`
/// (Eqs. 20, 22). Minimizing `f` maximizes the loss factor `eta = -f / (2 pi)`.
#[derive(Clone, Debug)]
pub struct LossFactorObjective {
    /// `A` and `B` as faer matrices, built on first request only ([`Newton`]
    /// never asks, and faer's aligned allocations cost more than a small solve).
    ///
    /// [`Newton`]: crate::Newton
    a: OnceLock<Mat<c64>>,
    b: OnceLock<Mat<c64>>,
    /// `A` and `B` row-major, for the inner loops (`bd` is empty when `B = I`).
    ad: Vec<c64>,
    bd: Vec<c64>,
    n: usize,
    /// `B = I`: `B z = z` is not multiplied out (the whitened problem).
    identity: bool,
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

/// `f(&mut scratch)` with `len` zeroed complex entries, on the stack when small.
fn with_scratch<R>(len: usize, f: impl FnOnce(&mut [c64]) -> R) -> R {
    if len <= 3 * SMALL_M {
        let mut buf = [ZERO; 3 * SMALL_M];
        f(&mut buf[..len])
    } else if len <= 3 * STACK_M {
        let mut buf = [ZERO; 3 * STACK_M];
        f(&mut buf[..len])
    } else {
        f(&mut vec![ZERO; len])
    }
}

/// `len` zeros without `calloc` (which glibc serves more slowly than `malloc` for
/// the few-element vectors met here).
pub(crate) fn zeros(len: usize) -> Vec<f64> {
    let mut v = Vec::with_capacity(len);
    v.resize(len, 0.0);
    v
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
        let row_major = |x: &Mat<c64>| (0..m * m).map(|k| x[(k / m, k % m)]).collect::<Vec<c64>>();
        Self {
            ad: row_major(&a),
            bd: row_major(&b),
            a: OnceLock::from(a),
            b: OnceLock::from(b),
            n: m - 1,
            identity: false,
        }
    }

    /// The Rayleigh quotient of `A` alone (`B = I`), as [`Newton`](crate::Newton)
    /// uses it after whitening; `B z = z` is then not multiplied out.
    ///
    /// # Panics
    /// If `A` is not square or smaller than `2 x 2`.
    pub fn with_identity_reference(a: Mat<c64>) -> Self {
        let m = a.nrows();
        assert!(m >= 2 && a.ncols() == m, "A must be square, at least 2 x 2");
        Self::identity_row_major(m, (0..m * m).map(|k| a[(k / m, k % m)]).collect())
    }

    /// [`with_identity_reference`](Self::with_identity_reference) from `A` row-major
    /// (`m x m`, `m >= 2`), without building a faer matrix.
    pub(crate) fn identity_row_major(m: usize, ad: Vec<c64>) -> Self {
        assert!(
            m >= 2 && ad.len() == m * m,
            "A must be square, at least 2 x 2"
        );
        Self {
            a: OnceLock::new(),
            b: OnceLock::new(),
            ad,
            bd: Vec::new(),
            n: m - 1,
            identity: true,
        }
    }

    /// Number of patches `n` (the objective has `2n` real unknowns).
    pub fn n_patches(&self) -> usize {
        self.n
    }

    /// The dissipation form `A` in use.
    pub fn dissipation(&self) -> &Mat<c64> {
        let m = self.n + 1;
        self.a
            .get_or_init(|| Mat::<c64>::from_fn(m, m, |i, j| self.ad[i * m + j]))
    }

    /// The reference form `B` in use (the identity after whitening).
    pub fn reference(&self) -> &Mat<c64> {
        let m = self.n + 1;
        self.b
            .get_or_init(|| Mat::<c64>::from_fn(m, m, |i, j| self.b_at(i, j)))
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

    #[inline]
    fn b_at(&self, i: usize, j: usize) -> c64 {
        if self.identity {
            if i == j {
                ONE
            } else {
                ZERO
            }
        } else {
            self.bd[i * (self.n + 1) + j]
        }
    }

    /// Scratch length of [`products`](Self::products).
    #[inline]
    fn scratch_len(&self) -> usize {
        3 * (self.n + 1)
    }

    /// `A z` into `buf[..m]`, `B z` into `buf[m..2m]` (and `z` into `buf[2m..]`);
    /// returns `(z^H A z, z^H B z)`. `d` is `m = n + 1`.
    #[inline(always)]
    fn products<D: Dim>(&self, d: D, x: &[f64], buf: &mut [c64]) -> (f64, f64) {
        let m = d.get();
        let n = m - 1;
        assert!(m == self.n + 1 && x.len() == 2 * n, "2n real unknowns");
        let (ad, x, buf) = (&self.ad[..m * m], &x[..2 * n], &mut buf[..3 * m]);
        let (az, rest) = buf.split_at_mut(m);
        let (bz, z) = rest.split_at_mut(m);
        for j in 0..n {
            z[j] = c64::new(x[j], x[n + j]);
        }
        z[n] = ONE;
        let num = form_into(ad, z, az);
        let den = if self.identity {
            let mut den = 0.0;
            for i in 0..m {
                bz[i] = z[i];
                den += z[i].norm_sqr();
            }
            den
        } else {
            form_into(&self.bd[..m * m], z, bz)
        };
        (num, den)
    }

    /// The generalized Rayleigh quotient `r = z^H A z / z^H B z = 2 pi eta` (Eq. 20).
    /// `NaN` when `z^H B z <= 0`.
    pub fn rayleigh(&self, x: &[f64]) -> f64 {
        let (num, den) = with_scratch(
            self.scratch_len(),
            |buf| with_dim!(self.n + 1, [2, 3], d => self.products(d, x, buf)),
        );
        if den > 0.0 {
            num / den
        } else {
            f64::NAN
        }
    }

    /// `(r, D)` with `buf[..n]` overwritten by `g = dr/dV*` and `buf[m..m + n]`
    /// holding `(B z)_{..n}`.
    #[inline(always)]
    fn first_order_into<D: Dim>(&self, d: D, x: &[f64], buf: &mut [c64]) -> (f64, f64) {
        let m = d.get();
        let (num, den) = self.products(d, x, buf);
        let r = num / den;
        let (g, bz) = buf[..2 * m].split_at_mut(m);
        for i in 0..m - 1 {
            g[i] = (g[i] - bz[i] * r) / den;
        }
        (r, den)
    }

    /// `r`, `D`, the Wirtinger gradient `g = dr/dV*` and `(B z)_{..n}`.
    fn first_order(&self, x: &[f64]) -> (f64, f64, Vec<c64>, Vec<c64>) {
        let m = self.n + 1;
        with_scratch(self.scratch_len(), |buf| {
            let (r, den) = self.first_order_into(Dyn(m), x, buf);
            (r, den, buf[..self.n].to_vec(), buf[m..m + self.n].to_vec())
        })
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
                        (self.ad[i * (n + 1) + j]
                            - self.b_at(i, j) * r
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

    /// `sign` times the real gradient of `r` into `out` (`2n` entries).
    fn real_gradient(&self, x: &[f64], sign: f64, out: &mut [f64]) {
        with_scratch(self.scratch_len(), |buf| {
            with_dim!(self.n + 1, [2, 3], d => {
                self.first_order_into(d, x, buf);
                Self::write_gradient(d, buf, sign, out);
            })
        });
    }

    /// `sign` times the real gradient from the Wirtinger `g` in `buf[..n]`.
    #[inline(always)]
    fn write_gradient<D: Dim>(d: D, buf: &[c64], sign: f64, out: &mut [f64]) {
        let n = d.get() - 1;
        let (g, out) = (&buf[..n], &mut out[..2 * n]);
        for k in 0..n {
            out[k] = 2.0 * sign * g[k].re;
            out[n + k] = 2.0 * sign * g[k].im;
        }
    }

    /// Real gradient of `r`: `dr/dx_k = 2 Re g_k`, `dr/dy_k = 2 Im g_k` (Eq. 22).
    pub fn rayleigh_gradient(&self, x: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; 2 * self.n];
        self.real_gradient(x, 1.0, &mut out);
        out
    }

    /// Real `2n x 2n` Hessian of `r`, from `H` and `C` (module docs), row-major.
    pub fn rayleigh_hessian(&self, x: &[f64]) -> Vec<Vec<f64>> {
        let k = 2 * self.n;
        let mut flat = vec![0.0; k * k];
        self.real_hessian(x, 1.0, &mut flat);
        flat.chunks(k).map(<[f64]>::to_vec).collect()
    }

    /// `sign` times the real Hessian of `r` into `out` (`2n x 2n`, row-major), entry
    /// by entry from the Wirtinger `H` and `C` without storing them.
    fn real_hessian(&self, x: &[f64], sign: f64, out: &mut [f64]) {
        with_scratch(self.scratch_len(), |buf| {
            with_dim!(self.n + 1, [2, 3], d => {
                let (r, den) = self.first_order_into(d, x, buf);
                self.write_hessian(d, buf, r, den, sign, out);
            })
        });
    }

    /// `sign` times the real Hessian from `g` (`buf[..n]`) and `(B z)_{..n}`
    /// (`buf[m..m + n]`) left by [`first_order_into`](Self::first_order_into).
    #[inline(always)]
    fn write_hessian<D: Dim>(
        &self,
        d: D,
        buf: &[c64],
        r: f64,
        den: f64,
        sign: f64,
        out: &mut [f64],
    ) {
        let m = d.get();
        let (n, k) = (m - 1, 2 * (m - 1));
        let (g, bz) = (&buf[..n], &buf[m..m + n]);
        let (ad, out) = (&self.ad[..m * m], &mut out[..k * k]);
        let (two, inv) = (2.0 * sign, 1.0 / den);
        for i in 0..n {
            for j in 0..n {
                let h = (ad[i * m + j]
                    - self.b_at(i, j) * r
                    - g[j].conj() * bz[i]
                    - g[i] * bz[j].conj())
                    * inv;
                let c = -(g[j] * bz[i] + g[i] * bz[j]) * inv;
                out[i * k + j] = two * (h + c).re;
                out[i * k + n + j] = two * (c - h).im;
                out[(n + i) * k + j] = two * (c + h).im;
                out[(n + i) * k + n + j] = two * (h - c).re;
            }
        }
    }

    /// `f = -r` (`+inf` where it is not finite) with its gradient into `grad`
    /// (`2n`) and Hessian into `hess` (`2n x 2n`, row-major) from one evaluation of
    /// `A z` and `B z`: what one Newton iteration needs at its new point.
    pub(crate) fn cost_gradient_hessian(
        &self,
        x: &[f64],
        grad: &mut [f64],
        hess: &mut [f64],
    ) -> f64 {
        let r = with_scratch(self.scratch_len(), |buf| {
            with_dim!(self.n + 1, [2, 3], d => {
                let (r, den) = self.first_order_into(d, x, buf);
                Self::write_gradient(d, buf, -1.0, grad);
                self.write_hessian(d, buf, r, den, -1.0, hess);
                r
            })
        });
        if r.is_finite() {
            -r
        } else {
            f64::INFINITY
        }
    }

    /// `r` at the chart centre `x = 0` of a `B = I` objective: `A_nn`.
    pub(crate) fn rayleigh_at_centre(&self) -> f64 {
        debug_assert!(self.identity);
        self.ad[self.n * (self.n + 1) + self.n].re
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
        let mut g = zeros(2 * self.n);
        self.real_gradient(x, -1.0, &mut g);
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
        let k = 2 * self.n;
        let mut flat = zeros(k * k);
        self.real_hessian(x, -1.0, &mut flat);
        if flat.iter().all(|v| v.is_finite()) {
            Ok(flat.chunks(k).map(<[f64]>::to_vec).collect())
        } else {
            Err(Error::msg("non-finite Hessian (z^H B z <= 0?)"))
        }
    }
}

/// A square real matrix, row-major: the Hessian type of [`ObjectiveRef`].
#[derive(Clone, Debug)]
pub(crate) struct FlatHessian {
    pub(crate) dim: usize,
    pub(crate) data: Vec<f64>,
}

impl FlatHessian {
    #[cfg(test)]
    pub(crate) fn at(&self, i: usize, j: usize) -> f64 {
        self.data[i * self.dim + j]
    }

    /// `H v`.
    pub(crate) fn dot_slice(&self, v: &[f64]) -> Vec<f64> {
        self.data
            .chunks(self.dim)
            .map(|row| row.iter().zip(v).map(|(a, b)| a * b).sum())
            .collect()
    }
}

impl ArgminDot<Vec<f64>, Vec<f64>> for FlatHessian {
    /// The matrix-vector product (what Steihaug and the trust region's model need).
    fn dot(&self, v: &Vec<f64>) -> Vec<f64> {
        self.dot_slice(v)
    }
}

/// `f = -r` of a borrowed [`LossFactorObjective`] with a [`FlatHessian`]: what
/// [`Newton`](crate::Newton) hands to argmin's executor (no copy of the forms).
#[derive(Clone, Copy)]
pub(crate) struct ObjectiveRef<'a>(pub(crate) &'a LossFactorObjective);

impl CostFunction for ObjectiveRef<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, x: &Self::Param) -> Result<f64, Error> {
        self.0.cost(x)
    }
}

impl Gradient for ObjectiveRef<'_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;

    fn gradient(&self, x: &Self::Param) -> Result<Vec<f64>, Error> {
        self.0.gradient(x)
    }
}

impl Hessian for ObjectiveRef<'_> {
    type Param = Vec<f64>;
    type Hessian = FlatHessian;

    fn hessian(&self, x: &Self::Param) -> Result<FlatHessian, Error> {
        let dim = 2 * self.0.n;
        let mut data = zeros(dim * dim);
        self.0.real_hessian(x, -1.0, &mut data);
        if data.iter().all(|v| v.is_finite()) {
            Ok(FlatHessian { dim, data })
        } else {
            Err(Error::msg("non-finite Hessian (z^H B z <= 0?)"))
        }
    }
}

/// `out = M z` for row-major `M` (`m x m`, `m = z.len()`); returns `Re z^H M z`.
#[inline(always)]
fn form_into(mat: &[c64], z: &[c64], out: &mut [c64]) -> f64 {
    let m = z.len();
    let mut form = 0.0;
    for i in 0..m {
        let mut s = ZERO;
        for j in 0..m {
            s += mat[i * m + j] * z[j];
        }
        out[i] = s;
        form += (z[i].conj() * s).re;
    }
    form
}
