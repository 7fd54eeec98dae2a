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

use crate::objective::{zeros, LossFactorObjective};
use crate::NAME;
use acld_core::control::{ControlProblem, SolveError};
use acld_core::pencil::Whitening;
#[cfg(test)]
use faer::Mat;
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
    /// `D`, the Cholesky factor `L` of `B~` and `L^{-1}` ([`Whitening`]).
    wh: Whitening,
}

impl Whitened {
    /// `L_ij`.
    #[inline]
    fn l(&self, i: usize, j: usize) -> c64 {
        self.wh.l(i, j)
    }

    /// `(L^{-1})_ij`.
    #[inline]
    fn l_inv(&self, i: usize, j: usize) -> c64 {
        self.wh.l_inv(i, j)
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

/// Whitens the pencil of a validated `problem` (module docs, [`Whitening`]).
/// Errors: `B` not positive definite beyond [`acld_core::pencil::SINGULAR_TOL`] of
/// the unit-diagonal `B~` (`Unbounded`).
pub(crate) fn whiten(problem: &ControlProblem) -> Result<Whitened, SolveError> {
    let (a, b) = (&problem.dissipation, &problem.reference);
    let m = a.nrows();
    let wh = Whitening::new(a, b)?;
    let sqrt_b: Vec<f64> = wh.equilibration().iter().map(|s| 1.0 / s).collect();
    let mut c = vec![ZERO; m * m];
    let mut t = [ZERO; 16];
    if m <= t.len() {
        wh.whitened_a_into(&mut c, &mut t[..m]);
    } else {
        wh.whitened_a_into(&mut c, &mut vec![ZERO; m]);
    }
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
        wh,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A seeded Hermitian positive definite pencil `(A, B) = (T^H P T, T^H Q T)`.
    fn pencil(n: usize, seed: u64) -> ControlProblem {
        let mut rng = acld_testkit::Rng::new(seed);
        let mut rnd = move || rng.between(-0.5, 0.5);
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

    /// Singular and indefinite `B` are `Unbounded`; non-finite entries and bad
    /// shapes are refused by the shared validation (`InvalidProblem`) before `whiten`.
    #[test]
    fn refuses_singular_indefinite_and_non_finite() {
        let checked = |p: &ControlProblem| {
            acld_core::pencil::validate(p, &Default::default(), NAME).and_then(|_| whiten(p))
        };
        let mut p = pencil(2, 3);
        let m = 3;
        // Rank one: B = b b^H.
        let bvec = [c64::new(1.0, 0.5), c64::new(-0.3, 0.2), c64::new(0.7, 0.0)];
        p.reference = Mat::<c64>::from_fn(m, m, |i, j| bvec[i] * bvec[j].conj());
        assert!(matches!(checked(&p), Err(SolveError::Unbounded { .. })));
        // Indefinite with a positive diagonal.
        p.reference =
            Mat::<c64>::from_fn(m, m, |i, j| c64::new(if i == j { 1.0 } else { 0.9 }, 0.0));
        p.reference[(0, 2)] = c64::new(-0.9, 0.0);
        p.reference[(2, 0)] = c64::new(-0.9, 0.0);
        match checked(&p) {
            Err(SolveError::Unbounded { min_eig }) => assert!(min_eig < 0.0),
            other => panic!("expected Unbounded, got {:?}", other.map(|w| w.rho)),
        }
        p.reference = Mat::<c64>::identity(m, m);
        p.dissipation[(1, 1)] = c64::new(f64::NAN, 0.0);
        assert!(matches!(
            checked(&p),
            Err(SolveError::InvalidProblem { .. })
        ));
        // No patch, and mismatched shapes.
        p.dissipation = Mat::<c64>::identity(1, 1);
        p.reference = Mat::<c64>::identity(1, 1);
        assert!(matches!(
            checked(&p),
            Err(SolveError::InvalidProblem { .. })
        ));
        p.dissipation = Mat::<c64>::identity(3, 3);
        p.reference = Mat::<c64>::identity(2, 2);
        assert!(matches!(
            checked(&p),
            Err(SolveError::InvalidProblem { .. })
        ));
    }
}
