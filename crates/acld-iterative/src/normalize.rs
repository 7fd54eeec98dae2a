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

use crate::objective::LossFactorObjective;
use crate::NAME;
use acld_core::control::{ControlProblem, SolveError};
use faer::{Mat, Side};
use num_complex::Complex64 as c64;

/// Square complex matrix, row-major (the sizes here are `n + 1` for a few patches,
/// where faer's dispatch costs more than the arithmetic).
#[derive(Clone, Debug)]
struct Dense {
    m: usize,
    data: Vec<c64>,
}

impl Dense {
    fn zeros(m: usize) -> Self {
        Self {
            m,
            data: vec![c64::new(0.0, 0.0); m * m],
        }
    }
    fn at(&self, i: usize, j: usize) -> c64 {
        self.data[i * self.m + j]
    }
    fn set(&mut self, i: usize, j: usize, v: c64) {
        self.data[i * self.m + j] = v;
    }
}

/// The whitened, normalized problem and the maps between `V` and the chart `y`.
pub(crate) struct Whitened {
    /// Rayleigh quotient of `(C~, I)` in `x = [Re y, Im y]`.
    pub(crate) objective: LossFactorObjective,
    /// `||C||_F`: `eta = rho r~ / (2 pi)`; zero when `A = 0`.
    pub(crate) rho: f64,
    /// `sqrt(B_ii)`, `i = 0 .. n`.
    sqrt_b: Vec<f64>,
    /// The Cholesky factor `L` of `B~` (lower triangular).
    l: Dense,
    /// `L^{-1}` (lower triangular).
    l_inv: Dense,
}

impl Whitened {
    /// `y` of the voltages `V`: `z' = L^H D^{-1} [V, 1]`, `y = z'_v / z'_n`.
    pub(crate) fn chart_of(&self, voltages: &[c64]) -> Vec<c64> {
        let m = self.l.m;
        let n = m - 1;
        let w: Vec<c64> = (0..m)
            .map(|i| {
                if i < n {
                    voltages[i] * self.sqrt_b[i]
                } else {
                    c64::new(self.sqrt_b[n], 0.0)
                }
            })
            .collect();
        // (L^H w)_i = sum_{j >= i} conj(L_ji) w_j.
        let zp: Vec<c64> = (0..m)
            .map(|i| (i..m).map(|j| self.l.at(j, i).conj() * w[j]).sum())
            .collect();
        (0..n).map(|i| zp[i] / zp[n]).collect()
    }

    /// The voltages `V` of a chart point `y`: `w = L^{-H} [y, 1]`, `V_k = w_k
    /// sqrt(B_nn / B_kk) / w_n`.
    pub(crate) fn voltages_of(&self, y: &[c64]) -> Vec<c64> {
        let m = self.l.m;
        let n = m - 1;
        let zp = |j: usize| if j < n { y[j] } else { c64::new(1.0, 0.0) };
        // (L^{-H} z')_i = sum_{j >= i} conj(Linv_ji) z'_j.
        let w: Vec<c64> = (0..m)
            .map(|i| (i..m).map(|j| self.l_inv.at(j, i).conj() * zp(j)).sum())
            .collect();
        (0..n)
            .map(|k| w[k] / w[n] * (self.sqrt_b[n] / self.sqrt_b[k]))
            .collect()
    }
}

fn failed(status: String) -> SolveError {
    SolveError::Failed {
        solver: NAME.into(),
        status,
    }
}

/// The smallest eigenvalue of `B~` relative to its largest (only on the rare path
/// where the Cholesky factor does not settle definiteness by itself).
fn min_eig_ratio(bt: &Dense) -> Result<f64, SolveError> {
    let m = bt.m;
    let mat = Mat::<c64>::from_fn(m, m, |i, j| bt.at(i, j));
    let eig = mat
        .self_adjoint_eigenvalues(Side::Lower)
        .map_err(|e| failed(format!("eigenvalues of the normalized B failed: {e:?}")))?;
    Ok(eig[0] / eig[m - 1])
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
    let finite = |x: &Mat<c64>| {
        (0..m).all(|i| (0..m).all(|j| x[(i, j)].re.is_finite() && x[(i, j)].im.is_finite()))
    };
    if !finite(a) || !finite(b) {
        return Err(failed("the forms A or B contain non-finite entries".into()));
    }
    let max_diag = (0..m).map(|i| b[(i, i)].re.abs()).fold(0.0, f64::max);
    if (0..m).any(|i| b[(i, i)].re <= 0.0) || max_diag == 0.0 {
        let min = (0..m).map(|i| b[(i, i)].re).fold(f64::INFINITY, f64::min);
        return Err(SolveError::Unbounded {
            min_eig: if max_diag > 0.0 {
                min.min(0.0) / max_diag
            } else {
                0.0
            },
        });
    }
    let sqrt_b: Vec<f64> = (0..m).map(|i| b[(i, i)].re.sqrt()).collect();
    // Hermitian parts, scaled to the unit diagonal of B.
    let mut at = Dense::zeros(m);
    let mut bt = Dense::zeros(m);
    for i in 0..m {
        for j in 0..m {
            let d = 0.5 / (sqrt_b[i] * sqrt_b[j]);
            at.set(i, j, (a[(i, j)] + a[(j, i)].conj()) * d);
            bt.set(i, j, (b[(i, j)] + b[(j, i)].conj()) * d);
        }
    }
    // Cholesky B~ = L L^H; a non-positive pivot means B is not definite.
    let mut l = Dense::zeros(m);
    for j in 0..m {
        let mut d = bt.at(j, j).re;
        for k in 0..j {
            d -= l.at(j, k).norm_sqr();
        }
        if d.is_nan() || d <= 0.0 {
            return Err(SolveError::Unbounded {
                min_eig: min_eig_ratio(&bt)?,
            });
        }
        let ljj = d.sqrt();
        l.set(j, j, c64::new(ljj, 0.0));
        for i in j + 1..m {
            let mut s = bt.at(i, j);
            for k in 0..j {
                s -= l.at(i, k) * l.at(j, k).conj();
            }
            l.set(i, j, s / ljj);
        }
    }
    // L^{-1} by forward substitution on the identity.
    let mut l_inv = Dense::zeros(m);
    for c in 0..m {
        for i in c..m {
            let mut s = if i == c {
                c64::new(1.0, 0.0)
            } else {
                c64::new(0.0, 0.0)
            };
            for k in c..i {
                s -= l.at(i, k) * l_inv.at(k, c);
            }
            l_inv.set(i, c, s / l.at(i, i).re);
        }
    }
    // lambda_min(B~) >= 1 / ||L^{-1}||_F^2 and lambda_max(B~) <= trace = m: when the
    // bound clears the threshold no eigenvalues are needed; otherwise decide exactly.
    let inv_fro2: f64 = l_inv.data.iter().map(|v| v.norm_sqr()).sum();
    if inv_fro2.is_nan() || 1.0 / inv_fro2 <= 1e-13 * m as f64 {
        let ratio = min_eig_ratio(&bt)?;
        if ratio.is_nan() || ratio <= 1e-13 {
            return Err(SolveError::Unbounded { min_eig: ratio });
        }
    }
    // C = L^{-1} A~ L^{-H}, Hermitian by construction up to rounding.
    let mut t = Dense::zeros(m); // L^{-1} A~
    for i in 0..m {
        for j in 0..m {
            t.set(i, j, (0..=i).map(|k| l_inv.at(i, k) * at.at(k, j)).sum());
        }
    }
    let mut c = Dense::zeros(m);
    for i in 0..m {
        for j in 0..=i {
            let v: c64 = (0..=j).map(|k| t.at(i, k) * l_inv.at(j, k).conj()).sum();
            c.set(i, j, v);
            c.set(j, i, v.conj());
        }
        let d = c.at(i, i).re;
        c.set(i, i, c64::new(d, 0.0));
    }
    let rho = c.data.iter().map(|v| v.norm_sqr()).sum::<f64>().sqrt();
    if !rho.is_finite() {
        return Err(failed("the whitened dissipation form is not finite".into()));
    }
    let inv = if rho > 0.0 { 1.0 / rho } else { 0.0 };
    let objective =
        LossFactorObjective::identity_row_major(m, c.data.iter().map(|v| v * inv).collect());
    Ok(Whitened {
        objective,
        rho,
        sqrt_b,
        l,
        l_inv,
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
            let s = w.l.at(n, n).re.powi(2);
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
