//! The normalized problem the trust region works on (see [`Newton`](crate::Newton),
//! "Scaling"): the pencil `(A, B)` whitened by the Cholesky factor of `B`.
//!
//! With `D = diag(B_ii)^{-1/2}`, `B~ = D B D = L L^H` (unit diagonal) and
//! `w = D^{-1} z`, the quotient is `z^H A z / z^H B z = z'^H C z' / z'^H z'` with
//! `z' = L^H w` and `C = L^{-1} (D A D) L^{-H}`. `L^H` is upper triangular with a
//! positive last diagonal entry, so `z'_n > 0` whenever `z_n = 1`: the chart
//! `z' = [y, 1]` is an affine, invertible change of the voltages, and `V = 0`
//! (passive) maps to a finite `y`. The objective is the Rayleigh quotient of
//! `C~ = C / ||C||_F` with the identity as reference form.

use crate::dim::{with_dim, Dim};
use crate::objective::{zeros, LossFactorObjective};
use crate::NAME;
use acld_core::control::{ControlProblem, SolveError};
use faer::{Mat, Side};
use num_complex::Complex64 as c64;

const ZERO: c64 = c64 { re: 0.0, im: 0.0 };

/// The whitened, normalized problem and the maps between `V` and the chart `y`.
pub(crate) struct Whitened {
    /// Rayleigh quotient of `(C~, I)` in `x = [Re y, Im y]`.
    pub(crate) objective: LossFactorObjective,
    /// `||C||_F`: `eta = rho r~ / (2 pi)`; zero when `A = 0`.
    pub(crate) rho: f64,
    /// `n + 1`.
    m: usize,
    /// `sqrt(B_ii)`, `i = 0 .. n`.
    sqrt_b: Vec<f64>,
    /// The Cholesky factor `L` of `B~` (lower triangular) and then `L^{-1}` (lower
    /// triangular), each `m x m` row-major (the sizes here are `n + 1` for a few
    /// patches, where faer's dispatch costs more than the arithmetic).
    factors: Vec<c64>,
}

impl Whitened {
    /// `L_ij`.
    #[inline]
    fn l(&self, i: usize, j: usize) -> c64 {
        self.factors[i * self.m + j]
    }

    /// `(L^{-1})_ij`.
    #[inline]
    fn l_inv(&self, i: usize, j: usize) -> c64 {
        self.factors[self.m * self.m + i * self.m + j]
    }

    /// `(L^H D^{-1} [V, 1])_i = sum_{j >= i} conj(L_ji) sqrt(B_jj) z_j`.
    fn lifted(&self, voltages: &[c64], i: usize) -> c64 {
        let m = self.m;
        let n = m - 1;
        let mut s = ZERO;
        for (j, v) in voltages[..n].iter().enumerate().skip(i) {
            s += self.l(j, i).conj() * (v * self.sqrt_b[j]);
        }
        s + self.l(n, i).conj() * self.sqrt_b[n]
    }

    /// `y` of the voltages `V`: `z' = L^H D^{-1} [V, 1]`, `y = z'_v / z'_n`.
    #[cfg(test)]
    pub(crate) fn chart_of(&self, voltages: &[c64]) -> Vec<c64> {
        let n = self.m - 1;
        let zn = self.lifted(voltages, n);
        (0..n).map(|i| self.lifted(voltages, i) / zn).collect()
    }

    /// `x = [Re y, Im y]` of the voltages `V` (see [`chart_of`](Self::chart_of)).
    pub(crate) fn chart_params_of(&self, voltages: &[c64]) -> Vec<f64> {
        let n = self.m - 1;
        let zn = self.lifted(voltages, n);
        let mut x = zeros(2 * n);
        for i in 0..n {
            let y = self.lifted(voltages, i) / zn;
            x[i] = y.re;
            x[n + i] = y.im;
        }
        x
    }

    /// The voltages `V` of a chart point `y`: `w = L^{-H} [y, 1]`, `V_k = w_k
    /// sqrt(B_nn / B_kk) / w_n`.
    #[cfg(test)]
    pub(crate) fn voltages_of(&self, y: &[c64]) -> Vec<c64> {
        self.voltages_of_params(&LossFactorObjective::params(y))
    }

    /// The voltages `V` of the chart point `x = [Re y, Im y]` (see
    /// [`voltages_of`](Self::voltages_of)).
    pub(crate) fn voltages_of_params(&self, x: &[f64]) -> Vec<c64> {
        let n = self.m - 1;
        // (L^{-H} z')_i = sum_{j >= i} conj(Linv_ji) z'_j, z' = [y, 1].
        let w = |i: usize| -> c64 {
            let mut s = ZERO;
            for j in i..n {
                s += self.l_inv(j, i).conj() * c64::new(x[j], x[n + j]);
            }
            s + self.l_inv(n, i).conj()
        };
        let wn = w(n);
        let mut v = Vec::with_capacity(n);
        for k in 0..n {
            v.push(w(k) / wn * (self.sqrt_b[n] / self.sqrt_b[k]));
        }
        v
    }
}

fn failed(status: String) -> SolveError {
    SolveError::Failed {
        solver: NAME.into(),
        status,
    }
}

/// The smallest eigenvalue of `B~` (`m x m`, row-major) relative to its largest
/// (only on the rare path where the Cholesky factor does not settle definiteness by
/// itself).
fn min_eig_ratio(bt: &[c64], m: usize) -> Result<f64, SolveError> {
    let mat = Mat::<c64>::from_fn(m, m, |i, j| bt[i * m + j]);
    let eig = mat
        .self_adjoint_eigenvalues(Side::Lower)
        .map_err(|e| failed(format!("eigenvalues of the normalized B failed: {e:?}")))?;
    Ok(eig[0] / eig[m - 1])
}

/// `f(&mut scratch)` with `len` zeroed complex entries, on the stack for a few
/// patches.
fn with_scratch<R>(len: usize, f: impl FnOnce(&mut [c64]) -> R) -> R {
    if len <= 3 * 3 * 3 {
        f(&mut [ZERO; 3 * 3 * 3][..len])
    } else if len <= 3 * 9 * 9 {
        f(&mut [ZERO; 3 * 9 * 9][..len])
    } else {
        f(&mut vec![ZERO; len])
    }
}

/// The factorization of [`whiten`] for `m = d`: `L`, `L^{-1}` and `C = L^{-1} A~ L^{-H}`
/// (all `m x m`, row-major) from `A`, `B` and `sqrt(B_ii)`; `scratch` holds `3 m^2`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn factor<D: Dim>(
    d: D,
    a: &Mat<c64>,
    b: &Mat<c64>,
    sqrt_b: &[f64],
    l: &mut [c64],
    l_inv: &mut [c64],
    c: &mut [c64],
    scratch: &mut [c64],
) -> Result<(), SolveError> {
    let m = d.get();
    let (sqrt_b, l, l_inv, c) = (
        &sqrt_b[..m],
        &mut l[..m * m],
        &mut l_inv[..m * m],
        &mut c[..m * m],
    );
    let scratch = &mut scratch[..3 * m * m];
    // Hermitian parts, scaled to the unit diagonal of B, row-major; then a row
    // of T = L^{-1} A~.
    let (at, rest) = scratch.split_at_mut(m * m);
    let (bt, t) = rest.split_at_mut(m * m);
    for j in 0..m {
        let (aj, bj) = (a.col_as_slice(j), b.col_as_slice(j));
        for i in 0..m {
            let scale = 0.5 / (sqrt_b[i] * sqrt_b[j]);
            // (i, j) gets x_ij / 2 here and conj(x_ji) / 2 from column i.
            at[i * m + j] += aj[i] * scale;
            bt[i * m + j] += bj[i] * scale;
            at[j * m + i] += aj[i].conj() * scale;
            bt[j * m + i] += bj[i].conj() * scale;
        }
    }
    // Cholesky B~ = L L^H; a non-positive pivot means B is not definite.
    for j in 0..m {
        let mut piv = bt[j * m + j].re;
        for k in 0..j {
            piv -= l[j * m + k].norm_sqr();
        }
        if piv.is_nan() || piv <= 0.0 {
            return Err(SolveError::Unbounded {
                min_eig: min_eig_ratio(bt, m)?,
            });
        }
        let ljj = piv.sqrt();
        l[j * m + j] = c64::new(ljj, 0.0);
        for i in j + 1..m {
            let mut s = bt[i * m + j];
            for k in 0..j {
                s -= l[i * m + k] * l[j * m + k].conj();
            }
            l[i * m + j] = s / ljj;
        }
    }
    // L^{-1} by forward substitution on the identity.
    for col in 0..m {
        for i in col..m {
            let mut s = if i == col { c64::new(1.0, 0.0) } else { ZERO };
            for k in col..i {
                s -= l[i * m + k] * l_inv[k * m + col];
            }
            l_inv[i * m + col] = s / l[i * m + i].re;
        }
    }
    // lambda_min(B~) >= 1 / ||L^{-1}||_F^2 and lambda_max(B~) <= trace = m: when
    // the bound clears the threshold no eigenvalues are needed; otherwise decide
    // exactly.
    let inv_fro2: f64 = l_inv.iter().map(|v| v.norm_sqr()).sum();
    if inv_fro2.is_nan() || 1.0 / inv_fro2 <= 1e-13 * m as f64 {
        let ratio = min_eig_ratio(bt, m)?;
        if ratio.is_nan() || ratio <= 1e-13 {
            return Err(SolveError::Unbounded { min_eig: ratio });
        }
    }
    // C = L^{-1} A~ L^{-H}, Hermitian by construction up to rounding; row i of
    // T = L^{-1} A~ gives row i of the lower triangle of C.
    let t = &mut t[..m];
    for i in 0..m {
        for j in 0..m {
            let mut s = ZERO;
            for k in 0..i + 1 {
                s += l_inv[i * m + k] * at[k * m + j];
            }
            t[j] = s;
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
    Ok(())
}

/// Whitens the pencil of `problem` (module docs). Errors: malformed shapes or
/// non-finite entries (`Failed`), `B` not positive definite beyond `lambda_min > 1e-13 lambda_max` of
/// the unit-diagonal `B~` (`Unbounded`).
pub(crate) fn whiten(problem: &ControlProblem) -> Result<Whitened, SolveError> {
    let (a, b) = (&problem.dissipation, &problem.reference);
    let m = a.nrows();
    if m < 2 || a.ncols() != m || b.nrows() != m || b.ncols() != m {
        return Err(failed(format!(
            "malformed pencil: A is {}x{}, B is {}x{} (need equal square sizes n+1 >= 2)",
            a.nrows(),
            a.ncols(),
            b.nrows(),
            b.ncols()
        )));
    }
    // Column slices: faer's checked indexing costs more than the arithmetic here.
    let finite = |x: &Mat<c64>| {
        (0..m).all(|j| {
            x.col_as_slice(j)
                .iter()
                .all(|v| v.re.is_finite() && v.im.is_finite())
        })
    };
    if !finite(a) || !finite(b) {
        return Err(failed("the forms A or B contain non-finite entries".into()));
    }
    let b_diag = |i: usize| b.col_as_slice(i)[i].re;
    let max_diag = (0..m).map(|i| b_diag(i).abs()).fold(0.0, f64::max);
    if (0..m).any(|i| b_diag(i) <= 0.0) || max_diag == 0.0 {
        let min = (0..m).map(b_diag).fold(f64::INFINITY, f64::min);
        return Err(SolveError::Unbounded {
            min_eig: if max_diag > 0.0 {
                min.min(0.0) / max_diag
            } else {
                0.0
            },
        });
    }
    let sqrt_b: Vec<f64> = (0..m).map(|i| b_diag(i).sqrt()).collect();
    let mut factors = vec![ZERO; 2 * m * m];
    let (l, l_inv) = factors.split_at_mut(m * m);
    let mut c = vec![ZERO; m * m];
    with_scratch(
        3 * m * m,
        |scratch| with_dim!(m, [2, 3], d => factor(d, a, b, &sqrt_b, l, l_inv, &mut c, scratch)),
    )?;
    let rho = c.iter().map(|v| v.norm_sqr()).sum::<f64>().sqrt();
    if !rho.is_finite() {
        return Err(failed("the whitened dissipation form is not finite".into()));
    }
    let inv = if rho > 0.0 { 1.0 / rho } else { 0.0 };
    for v in &mut c {
        *v *= inv;
    }
    Ok(Whitened {
        objective: LossFactorObjective::identity_row_major(m, c),
        rho,
        m,
        sqrt_b,
        factors,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A seeded Hermitian positive definite pencil `(A, B) = (T^H P T, T^H Q T)`.
    fn pencil(n: usize, seed: u64) -> ControlProblem {
        let mut s = seed;
        let mut rnd = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let m = n + 1;
        let rows = m + 3;
        let t = Mat::<c64>::from_fn(rows, m, |_, _| c64::new(rnd(), rnd()));
        let p = Mat::<c64>::from_fn(rows, rows, |_, _| c64::new(rnd(), rnd()));
        let q = Mat::<c64>::from_fn(rows, rows, |_, _| c64::new(rnd(), rnd()));
        let (p, q) = (p.adjoint() * &p, q.adjoint() * &q);
        ControlProblem {
            omega: 1.0,
            dissipation: t.adjoint() * &p * &t,
            reference: t.adjoint() * &q * &t,
            max_voltage: None,
            start: None,
        }
    }

    fn voltages(n: usize, k: usize) -> Vec<c64> {
        (0..n)
            .map(|i| c64::new(0.3 * (i + k) as f64 - 0.7, 1.1 - 0.2 * (i * k) as f64))
            .collect()
    }

    /// `V -> y -> V` is the identity, and `rho r~(y(V))` is the Rayleigh quotient of
    /// the original pencil at `V`.
    #[test]
    fn chart_round_trip_and_quotient() {
        for n in 1..=5 {
            let p = pencil(n, 10 + n as u64);
            let w = whiten(&p).expect("definite");
            for k in 0..4 {
                let v = voltages(n, k);
                let back = w.voltages_of(&w.chart_of(&v));
                for (a, b) in back.iter().zip(&v) {
                    assert!(
                        (a - b).norm() <= 1e-12 * (1.0 + b.norm()),
                        "n {n}: {a} vs {b}"
                    );
                }
                let x = LossFactorObjective::params(&w.chart_of(&v));
                let r = w.rho * w.objective.rayleigh(&x);
                let r0 = p.loss_factor(&v) * 2.0 * std::f64::consts::PI;
                assert!((r - r0).abs() <= 1e-12 * r0.abs(), "n {n}: {r} vs {r0}");
            }
        }
    }

    /// `y = 0` minimizes `z^H B z`, and the passive start sits at
    /// `||y||^2 = 1 / s - 1` with `s` the last Cholesky pivot squared.
    #[test]
    fn chart_centre_is_the_bending_null_voltage() {
        for n in 1..=5 {
            let p = pencil(n, 40 + n as u64);
            let w = whiten(&p).expect("definite");
            let vb = w.voltages_of(&vec![c64::new(0.0, 0.0); n]);
            let energy = |v: &[c64]| {
                let z = p.z_of(v);
                let m = n + 1;
                (0..m)
                    .map(|i| {
                        (0..m)
                            .map(|j| z[i].conj() * p.reference[(i, j)] * z[j])
                            .sum::<c64>()
                    })
                    .sum::<c64>()
                    .re
            };
            let e0 = energy(&vb);
            for k in 0..6 {
                let dv: Vec<c64> = voltages(n, k).iter().map(|d| d * 1e-3).collect();
                let moved: Vec<c64> = vb.iter().zip(&dv).map(|(a, b)| a + b).collect();
                assert!(energy(&moved) >= e0, "n {n}: V_B is not the minimum");
            }
            let y_p = w.chart_of(&vec![c64::new(0.0, 0.0); n]);
            let s = w.l(n, n).re.powi(2);
            let ny2: f64 = y_p.iter().map(|y| y.norm_sqr()).sum();
            assert!((ny2 - (1.0 / s - 1.0)).abs() <= 1e-10 * (1.0 / s), "n {n}");
        }
    }

    /// Singular and indefinite `B` are `Unbounded`, non-finite entries `Failed`.
    #[test]
    fn refuses_singular_indefinite_and_non_finite() {
        let mut p = pencil(2, 3);
        let m = 3;
        // Rank one: B = b b^H.
        let bvec = [c64::new(1.0, 0.5), c64::new(-0.3, 0.2), c64::new(0.7, 0.0)];
        p.reference = Mat::<c64>::from_fn(m, m, |i, j| bvec[i] * bvec[j].conj());
        assert!(matches!(whiten(&p), Err(SolveError::Unbounded { .. })));
        // Indefinite with a positive diagonal.
        p.reference =
            Mat::<c64>::from_fn(m, m, |i, j| c64::new(if i == j { 1.0 } else { 0.9 }, 0.0));
        p.reference[(0, 2)] = c64::new(-0.9, 0.0);
        p.reference[(2, 0)] = c64::new(-0.9, 0.0);
        match whiten(&p) {
            Err(SolveError::Unbounded { min_eig }) => assert!(min_eig < 0.0),
            other => panic!("expected Unbounded, got {:?}", other.map(|w| w.rho)),
        }
        p.reference = Mat::<c64>::identity(m, m);
        p.dissipation[(1, 1)] = c64::new(f64::NAN, 0.0);
        assert!(matches!(whiten(&p), Err(SolveError::Failed { .. })));
        // No patch, and mismatched shapes.
        p.dissipation = Mat::<c64>::identity(1, 1);
        p.reference = Mat::<c64>::identity(1, 1);
        assert!(matches!(whiten(&p), Err(SolveError::Failed { .. })));
        p.dissipation = Mat::<c64>::identity(3, 3);
        p.reference = Mat::<c64>::identity(2, 2);
        assert!(matches!(whiten(&p), Err(SolveError::Failed { .. })));
    }
}
