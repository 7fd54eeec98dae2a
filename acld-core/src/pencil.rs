//! The linear algebra of the control pencil `(A, B)` (Eqs. 19-23), in one place
//! for every backend: validation, equilibration, whitening `S B S = L L^H`, the
//! 2x2 generalized Hermitian eigenproblem in closed form, `z^H M z`, and the
//! degeneracy verdicts with one set of named tolerances.
//!
//! # Scale invariance
//! The entries of `A` and `B` are tiny in SI units (~1e-12 J/V^2) and the voltage
//! rows have other units than the load row. Every verdict is made on the
//! *equilibrated* pencil `S A S`, `S B S` with `S = diag(1 / sqrt(B_ii))` (unit
//! diagonal of `B`), so that it does not change when `A` and `B` are scaled
//! (together or apart) or the voltages are measured in another unit.
//!
//! # The verdicts
//! - `B` singular ([`SolveError::Unbounded`]): the smallest eigenvalue of `S B S`
//!   is at most [`SINGULAR_TOL`] of its largest (or `B` has a diagonal entry `<= 0`);
//! - a repeated top eigenvalue ([`SolveError::NotUnique`]): the top two
//!   generalized eigenvalues differ by at most [`REPEATED_TOL`] of the spectral radius;
//! - a direction at infinity ([`SolveError::AtInfinity`]): the top eigenvector
//!   `zs` (equilibrated coordinates) has `|zs_n| / |zs|` below [`AT_INFINITY_TOL`].

use crate::control::{ControlProblem, SolveError, SolveOptions};
use faer::{Mat, Side};
use num_complex::Complex64 as c64;
use std::f64::consts::PI;

/// `B` is singular when the smallest eigenvalue of the equilibrated `S B S` is at
/// most this fraction of its largest. The model's own pencils sit at `1e-9` and
/// above (one patch) or `1e-11` (sixteen patches near a resonance); a rank-deficient
/// `B` (one flexural mode, or fewer modes than patches) computes to `1e-16` and below.
/// Below `1e-12` the whitened pencil carries a relative error of `eps / 1e-12 = 2e-4`
/// and the answer would no longer be one.
pub const SINGULAR_TOL: f64 = 1e-12;

/// The top two generalized eigenvalues are equal (the maximizer not unique) when
/// they differ by at most this fraction of the spectral radius `max |lambda|`: the
/// whitened eigenvalues of an exactly repeated pair come out apart by up to
/// `eps cond(S B S)` of it (`1e-11` at a condition `1e5`), and a distinct pair
/// of the model is `1e-3` apart and more.
pub const REPEATED_TOL: f64 = 1e-10;

/// A generalized eigenvector `zs` (equilibrated coordinates, `z = S zs`) is a
/// direction at infinity (`V = z[0..n] / z[n]` unbounded) when `|zs_n| / |zs|` is below this.
pub const AT_INFINITY_TOL: f64 = 1e-10;

/// `A` or `B` is refused as not Hermitian when `max |M_ij - conj M_ji|` exceeds this
/// fraction of `max |M_ij|` (the model's forms are Hermitian to rounding).
pub const HERMITIAN_TOL: f64 = 1e-8;

const ZERO: c64 = c64 { re: 0.0, im: 0.0 };
const ONE: c64 = c64 { re: 1.0, im: 0.0 };

fn invalid(solver: &str, reason: String) -> SolveError {
    SolveError::InvalidProblem {
        solver: solver.into(),
        reason,
    }
}

/// Checks the pencil and the options: `A` and `B` square of equal size `n+1 >= 2`,
/// finite and Hermitian (to [`HERMITIAN_TOL`]); `max_voltage`, if given, one entry
/// per patch, each `>= 0` (`+inf` for none); `start`, if given, one finite entry per
/// patch. Returns `n`. Allocation-free.
pub fn validate(
    problem: &ControlProblem,
    options: &SolveOptions,
    solver: &str,
) -> Result<usize, SolveError> {
    let (a, b) = (&problem.dissipation, &problem.reference);
    let m = a.nrows();
    if m < 2 || a.ncols() != m || b.nrows() != m || b.ncols() != m {
        return Err(invalid(
            solver,
            format!(
                "malformed pencil: A is {}x{}, B is {}x{} (need equal square sizes n+1 >= 2)",
                a.nrows(),
                a.ncols(),
                b.nrows(),
                b.ncols()
            ),
        ));
    }
    let n = m - 1;
    for (name, x) in [("A", a), ("B", b)] {
        let (mut scale, mut asym) = (0.0f64, 0.0f64);
        for j in 0..m {
            let col = x.col_as_slice(j);
            for (i, v) in col.iter().enumerate() {
                if !(v.re.is_finite() && v.im.is_finite()) {
                    return Err(invalid(
                        solver,
                        format!("non-finite entry of {name} in the pencil at ({i}, {j})"),
                    ));
                }
                scale = scale.max(v.norm());
                asym = asym.max((v - x.col_as_slice(i)[j].conj()).norm());
            }
        }
        if asym > HERMITIAN_TOL * scale {
            return Err(invalid(
                solver,
                format!(
                    "{name} is not Hermitian (asymmetry {:e} relative)",
                    asym / scale
                ),
            ));
        }
    }
    if let Some(v) = &options.max_voltage {
        if v.len() != n {
            return Err(invalid(
                solver,
                format!("max_voltage has {} entries for {n} patches", v.len()),
            ));
        }
        if let Some((k, x)) = v.iter().enumerate().find(|(_, x)| x.is_nan() || **x < 0.0) {
            return Err(invalid(
                solver,
                format!("max_voltage[{k}] = {x} (limits are >= 0; +inf for none)"),
            ));
        }
    }
    if let Some(v) = &options.start {
        if v.len() != n || v.iter().any(|c| !(c.re.is_finite() && c.im.is_finite())) {
            return Err(invalid(
                solver,
                format!("start has {} finite entries, expected {n}", v.len()),
            ));
        }
    }
    Ok(n)
}

/// Equilibration factor `1 / sqrt(B_ii)`; a non-positive diagonal entry of the PSD
/// `B` means `B` is singular ([`SolveError::Unbounded`]).
pub fn equilibration_factor(b_ii: f64) -> Result<f64, SolveError> {
    let s = 1.0 / b_ii.sqrt();
    if b_ii > 0.0 && s.is_finite() {
        Ok(s)
    } else {
        Err(SolveError::Unbounded { min_eig: 0.0 })
    }
}

/// The singularity verdict on the eigenvalue ratio `lambda_min / lambda_max` of the
/// equilibrated `B` (NaN counts as singular).
pub fn check_definite(ratio: f64) -> Result<(), SolveError> {
    if ratio > SINGULAR_TOL {
        Ok(())
    } else {
        Err(SolveError::Unbounded {
            min_eig: reported_ratio(ratio),
        })
    }
}

/// The ratio an [`SolveError::Unbounded`] reports: 0 for NaN and for a negative
/// value within [`SINGULAR_TOL`] of 0 (rounding in a singular `B`); a value below
/// that is kept, since it says that `B` is indefinite, not a reference form at all.
fn reported_ratio(ratio: f64) -> f64 {
    if ratio.is_nan() || (-SINGULAR_TOL..0.0).contains(&ratio) {
        0.0
    } else {
        ratio
    }
}

/// Whether an eigenvector with `zn_rel = |z_n| / |z|` (equilibrated or patch-scaled
/// coordinates) is a direction at infinity: below [`AT_INFINITY_TOL`], or NaN.
pub fn at_infinity(zn_rel: f64) -> bool {
    zn_rel.is_nan() || zn_rel < AT_INFINITY_TOL
}

/// Whether the top two eigenvalues `l1 >= l2` coincide, relative to the spectral radius `scale`.
pub fn repeated(l1: f64, l2: f64, scale: f64) -> bool {
    l1 - l2 <= REPEATED_TOL * scale
}

/// The verdicts on the top eigenpair of an unlimited maximization: a repeated top
/// eigenvalue, then a direction at infinity. `scale` is the spectral radius.
pub fn check_top(l1: f64, l2: f64, scale: f64, zn_rel: f64) -> Result<(), SolveError> {
    if repeated(l1, l2, scale) {
        return Err(SolveError::NotUnique {
            loss_factor: l1 / (2.0 * PI),
        });
    }
    if at_infinity(zn_rel) {
        return Err(SolveError::AtInfinity {
            sup_loss_factor: l1 / (2.0 * PI),
            z_n: zn_rel,
        });
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// z^H M z
// ---------------------------------------------------------------------------

/// `z^H M z` (real part; `M` Hermitian).
pub fn hermitian_form(m: &Mat<c64>, z: &[c64]) -> f64 {
    let mut s = ZERO;
    for i in 0..z.len() {
        let mut row = ZERO;
        for (j, zj) in z.iter().enumerate() {
            row += m[(i, j)] * zj;
        }
        s += z[i].conj() * row;
    }
    s.re
}

/// `z_i` of `z = [V, 1]` without building `z`.
#[inline]
fn z_at(v: &[c64], i: usize) -> c64 {
    if i < v.len() {
        v[i]
    } else {
        ONE
    }
}

/// `z^H M z` (real part) at `z = [V, 1]`, without building `z` (the same sums in
/// the same order as [`hermitian_form`]).
pub fn form_at(m: &Mat<c64>, v: &[c64]) -> f64 {
    let k = v.len() + 1;
    let mut s = ZERO;
    for i in 0..k {
        let mut row = ZERO;
        for j in 0..k {
            // Column slices: faer's checked indexing costs more than the product.
            row += m.col_as_slice(j)[i] * z_at(v, j);
        }
        s += z_at(v, i).conj() * row;
    }
    s.re
}

/// Loss factor `z^H A z / (2 pi z^H B z)` at `z = [V, 1]` (Eq. 20), without allocating.
pub fn loss_factor_at(a: &Mat<c64>, b: &Mat<c64>, v: &[c64]) -> f64 {
    form_at(a, v) / (2.0 * PI * form_at(b, v))
}

/// Relative eigen-residual `||A z - lambda B z|| / (||A||_F ||z||)` at `z = [V, 1]`.
pub fn relative_residual(a: &Mat<c64>, b: &Mat<c64>, v: &[c64], lambda: f64) -> f64 {
    let k = v.len() + 1;
    let (mut r2, mut a2, mut z2) = (0.0, 0.0, 0.0);
    for i in 0..k {
        let mut row = ZERO;
        for j in 0..k {
            row += (a[(i, j)] - b[(i, j)] * lambda) * z_at(v, j);
            a2 += a[(i, j)].norm_sqr();
        }
        r2 += row.norm_sqr();
        z2 += z_at(v, i).norm_sqr();
    }
    let den = (a2 * z2).sqrt();
    if den > 0.0 {
        r2.sqrt() / den
    } else {
        0.0
    }
}

// ---------------------------------------------------------------------------
// The 2x2 pencil in closed form
// ---------------------------------------------------------------------------

/// A 2x2 complex matrix, row-major.
pub type M2 = [[c64; 2]; 2];

/// Hermitian part of a 2x2 `faer` matrix.
pub fn m2(m: &Mat<c64>) -> M2 {
    let m01 = (m[(0, 1)] + m[(1, 0)].conj()) * 0.5;
    [
        [c64::new(m[(0, 0)].re, 0.0), m01],
        [m01.conj(), c64::new(m[(1, 1)].re, 0.0)],
    ]
}

/// `u^H M v` for 2-vectors.
#[inline]
pub fn form2(u: &[c64; 2], m: &M2, v: &[c64; 2]) -> c64 {
    let mv = [
        m[0][0] * v[0] + m[0][1] * v[1],
        m[1][0] * v[0] + m[1][1] * v[1],
    ];
    u[0].conj() * mv[0] + u[1].conj() * mv[1]
}

/// Eigen-decomposition of the 2x2 Hermitian `[[c00, c01], [conj c01, c11]]`:
/// eigenvalues descending and the matching orthonormal eigenvectors (`vecs[k]` is
/// the k-th). Closed form, free of cancellation in the gap and the eigenvectors
/// (the gap is `2 hypot((c00 - c11) / 2, |c01|)`, a sum of squares).
pub fn hermitian2_eig(c00: f64, c11: f64, c01: c64) -> ([f64; 2], [[c64; 2]; 2]) {
    let mean = 0.5 * (c00 + c11);
    let delta = 0.5 * (c00 - c11);
    let h = delta.hypot(c01.norm());
    // Of the two null vectors of C - (mean + h) I, the one without cancellation.
    let y = if h == 0.0 {
        [ONE, ZERO]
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

/// Both generalized eigenpairs of a 2x2 Hermitian pencil, descending.
#[derive(Clone, Copy, Debug)]
pub struct Eig2 {
    /// Generalized eigenvalues `lambda = 2 pi eta`, descending.
    pub lambda: [f64; 2],
    /// `B`-orthonormal eigenvectors (`x[k]` is the k-th; `x^H B x = I`).
    pub x: [[c64; 2]; 2],
    /// `|zs_1| / |zs|` of each, in equilibrated coordinates (`x = S zs`).
    pub zn_rel: [f64; 2],
}

/// The equilibration `S = diag(s0, s1)` of a 2x2 `B`, `|beta| = |B_01| s0 s1` and the
/// singularity verdict on the equilibrated `S B S` (eigenvalues `1 +- |beta|`).
fn equilibrate2(b: &M2) -> Result<([f64; 2], f64), SolveError> {
    let s = [
        equilibration_factor(b[0][0].re)?,
        equilibration_factor(b[1][1].re)?,
    ];
    let beta = b[0][1].norm() * s[0] * s[1];
    check_definite((1.0 - beta) / (1.0 + beta))?;
    Ok((s, beta))
}

/// The generalized eigenpairs of the 2x2 Hermitian pencil `(A, B)` in closed form,
/// without allocation: `S B S = [[1, beta], [conj beta, 1]]` has the exact
/// eigenvectors `[1, +-p] / sqrt 2` (`p = conj beta / |beta|`, eigenvalues
/// `1 +- |beta|`), which whiten it, and the whitened `A` is a 2x2 Hermitian
/// eigenproblem ([`hermitian2_eig`]). [`SolveError::Unbounded`] when `B` is singular.
///
/// The whitened eigenvalues carry an absolute error of order eps `max |lambda|`.
/// Where the bottom eigenvalue dominates (a tiny voltage limit folded into `A`),
/// that is coarse for the top pair, which is then polished on `det(A - lambda B) = 0`
/// and its null vector, evaluated from the entries.
pub fn geig2(a: &M2, b: &M2) -> Result<Eig2, SolveError> {
    let (d, beta) = equilibrate2(b)?;
    let p = if beta > 0.0 {
        b[0][1].conj() / b[0][1].norm()
    } else {
        ONE
    };
    // W = S [q+ / sqrt(1 + |beta|), q- / sqrt(1 - |beta|)], q+- = [1, +-p] / sqrt 2.
    let (fp, fm) = (
        1.0 / (2.0 * (1.0 + beta)).sqrt(),
        1.0 / (2.0 * (1.0 - beta)).sqrt(),
    );
    let wp = [c64::new(d[0] * fp, 0.0), p * (d[1] * fp)];
    let wm = [c64::new(d[0] * fm, 0.0), -p * (d[1] * fm)];
    let (lam, y) = hermitian2_eig(
        form2(&wp, a, &wp).re,
        form2(&wm, a, &wm).re,
        form2(&wp, a, &wm),
    );
    let x = |y: [c64; 2]| [wp[0] * y[0] + wm[0] * y[1], wp[1] * y[0] + wm[1] * y[1]];
    let (mut lam, mut top) = (lam, x(y[0]));
    if lam[1].abs() > 16.0 * lam[0].abs() {
        lam[0] = polish_top(a, b, lam[0]);
        if let Some(v) = null_vector(a, b, lam[0]) {
            top = v;
        }
    }
    let bottom = x(y[1]);
    let zn_rel = |x: &[c64; 2]| {
        let zs = [x[0] / d[0], x[1] / d[1]];
        zs[1].norm() / zs[0].norm().hypot(zs[1].norm())
    };
    Ok(Eig2 {
        lambda: lam,
        zn_rel: [zn_rel(&top), zn_rel(&bottom)],
        x: [top, bottom],
    })
}

/// The `B`-normalized null vector of `A - lambda B` from the row whose diagonal
/// entry cancels less relative to the row's size.
fn null_vector(a: &M2, b: &M2, lam: f64) -> Option<[c64; 2]> {
    let p = c64::new(a[0][0].re - lam * b[0][0].re, 0.0);
    let r = c64::new(a[1][1].re - lam * b[1][1].re, 0.0);
    let q = a[0][1] - b[0][1] * lam;
    let err0 = (a[0][0].re.abs() + (lam * b[0][0].re).abs()) / (p.norm() + q.norm());
    let err1 = (a[1][1].re.abs() + (lam * b[1][1].re).abs()) / (r.norm() + q.norm());
    let v = if err0 <= err1 {
        [-q, p]
    } else {
        [r, -q.conj()]
    };
    let n2 = form2(&v, b, &v).re;
    (n2 > 0.0 && n2.is_finite()).then(|| {
        let s = 1.0 / n2.sqrt();
        [v[0] * s, v[1] * s]
    })
}

/// `det(A - lambda B)` and its derivative in `lambda`, from the entries.
fn char_poly(a: &M2, b: &M2, lam: f64) -> (f64, f64) {
    let p = a[0][0].re - lam * b[0][0].re;
    let r = a[1][1].re - lam * b[1][1].re;
    let q = a[0][1] - b[0][1] * lam;
    (
        p * r - q.norm_sqr(),
        -b[0][0].re * r - b[1][1].re * p + 2.0 * (q.conj() * b[0][1]).re,
    )
}

/// Newton steps on `det(A - lambda B) = 0` from `lam`, each kept only while it
/// lowers the residual (so the result is never worse than the start).
fn polish_top(a: &M2, b: &M2, lam: f64) -> f64 {
    let (mut lam, (mut f, mut df)) = (lam, char_poly(a, b, lam));
    for _ in 0..3 {
        if !(df != 0.0) {
            break;
        }
        let next = lam - f / df;
        let (fn_, dfn) = char_poly(a, b, next);
        // NaN-safe: stop unless the residual strictly fell.
        if fn_.abs().partial_cmp(&f.abs()) != Some(std::cmp::Ordering::Less) {
            break;
        }
        (lam, f, df) = (next, fn_, dfn);
    }
    lam
}

// ---------------------------------------------------------------------------
// Whitening of the general pencil: S B S = L L^H
// ---------------------------------------------------------------------------

/// The whitening of `B`: `S = diag(1 / sqrt(B_ii))`, the Cholesky factor `L` of
/// `S B S` (unit diagonal) and `L^{-1}`, so that `W = S L^{-H}` has `W^H B W = I`
/// and `W^H A W = L^{-1} (S A S) L^{-H}` is the whitened `A`. `L^H` is upper
/// triangular with a positive last diagonal entry, so `z_n = 1` maps to a positive
/// last coordinate (the chart of the Newton backend rests on this).
#[derive(Clone, Debug, Default)]
pub struct Whitening {
    /// `m = n + 1`.
    m: usize,
    /// `S_ii = 1 / sqrt(B_ii)`.
    s: Vec<f64>,
    /// `L` (lower triangular), `m x m` row-major.
    l: Vec<c64>,
    /// `L^{-1}` (lower triangular), `m x m` row-major.
    l_inv: Vec<c64>,
    /// The Hermitian parts `S A S` and `S B S`, row-major.
    at: Vec<c64>,
    bt: Vec<c64>,
}

impl Whitening {
    /// Whitens `B` of `problem` (and equilibrates `A` alongside), reusing this
    /// value's buffers. [`SolveError::Unbounded`] when `B` is singular (a diagonal
    /// entry `<= 0`, a Cholesky pivot `<= 0`, or [`check_definite`] on the
    /// equilibrated `S B S`). The problem must have passed [`validate`].
    pub fn factor(&mut self, a: &Mat<c64>, b: &Mat<c64>) -> Result<(), SolveError> {
        let m = a.nrows();
        self.m = m;
        self.s.clear();
        for i in 0..m {
            self.s.push(equilibration_factor(b.col_as_slice(i)[i].re)?);
        }
        for buf in [&mut self.l, &mut self.l_inv, &mut self.at, &mut self.bt] {
            buf.clear();
            buf.resize(m * m, ZERO);
        }
        match m {
            2 => factor_into(
                2,
                a,
                b,
                &self.s,
                &mut self.l,
                &mut self.l_inv,
                &mut self.at,
                &mut self.bt,
            ),
            3 => factor_into(
                3,
                a,
                b,
                &self.s,
                &mut self.l,
                &mut self.l_inv,
                &mut self.at,
                &mut self.bt,
            ),
            _ => factor_into(
                m,
                a,
                b,
                &self.s,
                &mut self.l,
                &mut self.l_inv,
                &mut self.at,
                &mut self.bt,
            ),
        }
    }

    /// A new whitening of `(A, B)` (see [`Whitening::factor`]).
    pub fn new(a: &Mat<c64>, b: &Mat<c64>) -> Result<Self, SolveError> {
        let mut w = Self::default();
        w.factor(a, b)?;
        Ok(w)
    }

    /// `m = n + 1`.
    pub fn dim(&self) -> usize {
        self.m
    }

    /// `S_ii = 1 / sqrt(B_ii)`.
    pub fn equilibration(&self) -> &[f64] {
        &self.s
    }

    /// `L_ij`.
    #[inline]
    pub fn l(&self, i: usize, j: usize) -> c64 {
        self.l[i * self.m + j]
    }

    /// `(L^{-1})_ij`.
    #[inline]
    pub fn l_inv(&self, i: usize, j: usize) -> c64 {
        self.l_inv[i * self.m + j]
    }

    /// The whitened `A`, `C = L^{-1} (S A S) L^{-H}` (Hermitian), into `c` (`m x m`
    /// row-major); `t` is scratch of `m` entries.
    pub fn whitened_a_into(&self, c: &mut [c64], t: &mut [c64]) {
        let m = self.m;
        match m {
            2 => whiten_into(2, &self.l_inv, &self.at, c, t),
            3 => whiten_into(3, &self.l_inv, &self.at, c, t),
            _ => whiten_into(m, &self.l_inv, &self.at, c, t),
        }
    }

    /// The whitened `A` as a matrix.
    pub fn whitened_a(&self) -> Mat<c64> {
        let m = self.m;
        let mut c = vec![ZERO; m * m];
        let mut t = vec![ZERO; m];
        self.whitened_a_into(&mut c, &mut t);
        Mat::from_fn(m, m, |i, j| c[i * m + j])
    }

    /// `W = S L^{-H}` (`W^H B W = I`).
    pub fn w(&self) -> Mat<c64> {
        let m = self.m;
        Mat::from_fn(m, m, |i, j| self.l_inv(j, i).conj() * self.s[i])
    }

    /// `zs = L^{-H} y` (equilibrated coordinates) of a whitened vector `y`.
    pub fn equilibrated_of(&self, y: &[c64], zs: &mut [c64]) {
        let m = self.m;
        for (i, zi) in zs.iter_mut().enumerate().take(m) {
            let mut v = ZERO;
            for (j, yj) in y.iter().enumerate().skip(i) {
                v += self.l_inv(j, i).conj() * yj;
            }
            *zi = v;
        }
    }
}

/// The smallest eigenvalue of `S B S` (`m x m`, row-major) relative to its largest
/// (only where the Cholesky factor does not settle definiteness by itself).
fn min_eig_ratio(bt: &[c64], m: usize) -> Result<f64, SolveError> {
    let mat = Mat::<c64>::from_fn(m, m, |i, j| bt[i * m + j]);
    let eig = mat
        .self_adjoint_eigenvalues(Side::Lower)
        .map_err(|e| SolveError::Failed {
            solver: "pencil".into(),
            status: format!("eigenvalues of the equilibrated B failed: {e:?}"),
        })?;
    Ok(eig[0] / eig[m - 1])
}

/// The factorization of [`Whitening::factor`] for size `m` (inlined for `m = 2, 3`
/// so that the loops unroll).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn factor_into(
    m: usize,
    a: &Mat<c64>,
    b: &Mat<c64>,
    s: &[f64],
    l: &mut [c64],
    l_inv: &mut [c64],
    at: &mut [c64],
    bt: &mut [c64],
) -> Result<(), SolveError> {
    let (s, l, l_inv, at, bt) = (
        &s[..m],
        &mut l[..m * m],
        &mut l_inv[..m * m],
        &mut at[..m * m],
        &mut bt[..m * m],
    );
    // Hermitian parts, scaled to the unit diagonal of B, row-major.
    for j in 0..m {
        let (aj, bj) = (a.col_as_slice(j), b.col_as_slice(j));
        for i in 0..m {
            let scale = 0.5 * s[i] * s[j];
            // (i, j) gets x_ij / 2 here and conj(x_ji) / 2 from column i.
            at[i * m + j] += aj[i] * scale;
            bt[i * m + j] += bj[i] * scale;
            at[j * m + i] += aj[i].conj() * scale;
            bt[j * m + i] += bj[i].conj() * scale;
        }
    }
    // Cholesky S B S = L L^H; a non-positive pivot means B is not definite.
    for j in 0..m {
        let mut piv = bt[j * m + j].re;
        for k in 0..j {
            piv -= l[j * m + k].norm_sqr();
        }
        if piv.is_nan() || piv <= 0.0 {
            let ratio = min_eig_ratio(bt, m)?;
            return Err(SolveError::Unbounded {
                min_eig: reported_ratio(ratio.min(0.0)),
            });
        }
        let ljj = piv.sqrt();
        l[j * m + j] = c64::new(ljj, 0.0);
        for i in j + 1..m {
            let mut v = bt[i * m + j];
            for k in 0..j {
                v -= l[i * m + k] * l[j * m + k].conj();
            }
            l[i * m + j] = v / ljj;
        }
    }
    // L^{-1} by forward substitution on the identity.
    for col in 0..m {
        for i in col..m {
            let mut v = if i == col { ONE } else { ZERO };
            for k in col..i {
                v -= l[i * m + k] * l_inv[k * m + col];
            }
            l_inv[i * m + col] = v / l[i * m + i].re;
        }
    }
    // lambda_min >= 1 / ||L^{-1}||_F^2 and lambda_max <= trace = m: when the bound
    // clears the threshold no eigenvalues are needed; otherwise decide exactly.
    let inv_fro2: f64 = l_inv.iter().map(|v| v.norm_sqr()).sum();
    if inv_fro2.is_nan() || 1.0 / inv_fro2 <= SINGULAR_TOL * m as f64 {
        check_definite(min_eig_ratio(bt, m)?)?;
    }
    Ok(())
}

/// `C = L^{-1} At L^{-H}` for size `m`; row `i` of `T = L^{-1} At` gives row `i`
/// of the lower triangle of `C`.
#[inline(always)]
fn whiten_into(m: usize, l_inv: &[c64], at: &[c64], c: &mut [c64], t: &mut [c64]) {
    let (l_inv, at, c, t) = (&l_inv[..m * m], &at[..m * m], &mut c[..m * m], &mut t[..m]);
    for i in 0..m {
        for j in 0..m {
            let mut v = ZERO;
            for k in 0..i + 1 {
                v += l_inv[i * m + k] * at[k * m + j];
            }
            t[j] = v;
        }
        for j in 0..i + 1 {
            let mut v = ZERO;
            for k in 0..j + 1 {
                v += t[k] * l_inv[j * m + k].conj();
            }
            c[i * m + j] = v;
            c[j * m + i] = v.conj();
        }
        c[i * m + i].im = 0.0;
    }
}

// ---------------------------------------------------------------------------
// All generalized eigenpairs of the general pencil
// ---------------------------------------------------------------------------

/// All generalized eigenpairs of `(A, B)`, descending.
#[derive(Clone, Debug, Default)]
pub struct GeneralEig {
    /// Eigenvalues `lambda = 2 pi eta`, descending.
    pub lambdas: Vec<f64>,
    /// `B`-normalized eigenvectors in original coordinates (one per eigenvalue).
    pub vectors: Vec<Vec<c64>>,
    /// `|zs_n| / |zs|` in equilibrated coordinates.
    pub zn_rel: Vec<f64>,
}

fn evd_failed(what: &str) -> SolveError {
    SolveError::Failed {
        solver: "eigen".into(),
        status: format!("the Hermitian eigen-decomposition of {what} did not converge"),
    }
}

/// Eigenvalues (descending) and the matching orthonormal eigenvectors (columns)
/// of the Hermitian part of `m` (closed form for 2x2, faer otherwise).
pub fn hermitian_eig_desc(m: &Mat<c64>) -> Result<(Vec<f64>, Mat<c64>), SolveError> {
    let n = m.nrows();
    if n == 2 {
        let c01 = (m[(0, 1)] + m[(1, 0)].conj()) * 0.5;
        let (vals, vecs) = hermitian2_eig(m[(0, 0)].re, m[(1, 1)].re, c01);
        return Ok((vals.to_vec(), Mat::from_fn(2, 2, |i, j| vecs[j][i])));
    }
    let h = Mat::from_fn(n, n, |i, j| (m[(i, j)] + m[(j, i)].conj()) * 0.5);
    let evd = h
        .self_adjoint_eigen(Side::Lower)
        .map_err(|_| evd_failed("a Hermitian matrix"))?;
    let s = evd.S().column_vector();
    let u = evd.U();
    let vals: Vec<f64> = (0..n).rev().map(|j| s[j].re).collect();
    let vecs = Mat::from_fn(n, n, |i, j| u[(i, n - 1 - j)]);
    Ok((vals, vecs))
}

/// All generalized eigenpairs of a validated pencil: whiten ([`Whitening`]), the
/// Hermitian eigenproblem of the whitened `A` (faer), `zs = L^{-H} y`, `z = S zs`.
pub fn general_eig(a: &Mat<c64>, b: &Mat<c64>) -> Result<GeneralEig, SolveError> {
    let wh = Whitening::new(a, b)?;
    let m = wh.dim();
    let c = wh.whitened_a();
    let ec = c
        .self_adjoint_eigen(Side::Lower)
        .map_err(|_| evd_failed("the whitened A"))?;
    let y = ec.U();
    let s = wh.equilibration();
    let mut out = GeneralEig {
        lambdas: Vec::with_capacity(m),
        vectors: Vec::with_capacity(m),
        zn_rel: Vec::with_capacity(m),
    };
    let mut yk = vec![ZERO; m];
    let mut zs = vec![ZERO; m];
    for k in (0..m).rev() {
        out.lambdas.push(ec.S().column_vector()[k].re);
        for (i, v) in yk.iter_mut().enumerate() {
            *v = y[(i, k)];
        }
        wh.equilibrated_of(&yk, &mut zs);
        let nz = zs.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
        out.zn_rel.push(zs[m - 1].norm() / nz);
        out.vectors
            .push(zs.iter().zip(s).map(|(x, si)| x * si).collect());
    }
    Ok(out)
}

/// The unlimited maximum of the loss factor: the top generalized eigenvector
/// scaled to `z_n = 1`, after the verdicts ([`check_top`]). Returns the voltages
/// and `lambda = 2 pi eta_max`. For one patch the closed form ([`geig2`]) unless
/// `closed_form` is false.
pub fn maximize(
    problem: &ControlProblem,
    closed_form: bool,
) -> Result<(Vec<c64>, f64), SolveError> {
    let (a, b) = (&problem.dissipation, &problem.reference);
    let n = a.nrows() - 1;
    if n == 1 && closed_form {
        let e = geig2(&m2(a), &m2(b))?;
        let scale = e.lambda[0].abs().max(e.lambda[1].abs());
        check_top(e.lambda[0], e.lambda[1], scale, e.zn_rel[0])?;
        let top = e.x[0];
        Ok((vec![top[0] / top[1]], e.lambda[0]))
    } else {
        let g = general_eig(a, b)?;
        let scale = g.lambdas[0].abs().max(g.lambdas[n].abs());
        check_top(g.lambdas[0], g.lambdas[1], scale, g.zn_rel[0])?;
        let z = &g.vectors[0];
        Ok((z[..n].iter().map(|x| x / z[n]).collect(), g.lambdas[0]))
    }
}
