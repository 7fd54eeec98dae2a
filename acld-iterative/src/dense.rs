//! Small real symmetric kernels for the `2n x 2n` Hessians: a Cholesky solve (the
//! plain Newton step) and the extreme eigenvalues (the second-order check). At the
//! sizes met here (a few patches) faer's dispatch and aligned allocations cost more
//! than the arithmetic; above [`JACOBI_MAX`] the eigenvalues come from faer.

use crate::dim::{with_dim, Dim};
use crate::objective::FlatHessian;
use faer::{Mat, Side};

/// Largest dimension whose eigenvalues are found by cyclic Jacobi.
const JACOBI_MAX: usize = 8;

/// Largest dimension whose `k x k` workspace lives on the stack.
const STACK_K: usize = 8;

/// `f(&mut workspace)` with `len` zeroed entries, on the stack up to `STACK_K^2`.
fn with_workspace<R>(len: usize, f: impl FnOnce(&mut [f64]) -> R) -> R {
    if len <= 4 * 4 {
        f(&mut [0.0; 4 * 4][..len])
    } else if len <= STACK_K * STACK_K {
        f(&mut [0.0; STACK_K * STACK_K][..len])
    } else {
        f(&mut vec![0.0; len])
    }
}

/// `(H + H^T) / 2` into `s`, row-major.
#[inline(always)]
fn symmetric_into<D: Dim>(d: D, h: &FlatHessian, s: &mut [f64]) {
    let k = d.get();
    let (h, s) = (&h.data[..k * k], &mut s[..k * k]);
    for i in 0..k {
        for j in 0..k {
            s[i * k + j] = 0.5 * (h[i * k + j] + h[j * k + i]);
        }
    }
}

/// The Newton step `-H^{-1} g` if `H` is positive definite (Cholesky succeeds and
/// the step is finite), else `None`.
#[cfg(test)]
pub(crate) fn newton_step(h: &FlatHessian, g: &[f64]) -> Option<Vec<f64>> {
    let mut p = vec![0.0; g.len()];
    newton_step_into(h, g, &mut p).then_some(p)
}

/// Writes the Newton step `-H^{-1} g` into `p` and returns `true` if `H` is positive
/// definite (Cholesky succeeds) and the step is finite; `false` (with `p`
/// unspecified) otherwise.
pub(crate) fn newton_step_into(h: &FlatHessian, g: &[f64], p: &mut [f64]) -> bool {
    let k = h.dim;
    assert!(g.len() == k && p.len() == k && h.data.len() == k * k);
    with_workspace(
        k * k,
        |l| with_dim!(k, [2, 4], d => cholesky_solve(d, h, g, p, l)),
    )
}

#[inline(always)]
fn cholesky_solve<D: Dim>(d: D, h: &FlatHessian, g: &[f64], p: &mut [f64], l: &mut [f64]) -> bool {
    let k = d.get();
    let (g, p, l) = (&g[..k], &mut p[..k], &mut l[..k * k]);
    symmetric_into(d, h, l);
    // In-place Cholesky, lower triangle.
    for j in 0..k {
        let mut s = l[j * k + j];
        for q in 0..j {
            s -= l[j * k + q] * l[j * k + q];
        }
        if s.is_nan() || s <= 0.0 {
            return false;
        }
        let ljj = s.sqrt();
        l[j * k + j] = ljj;
        for i in j + 1..k {
            let mut s = l[i * k + j];
            for q in 0..j {
                s -= l[i * k + q] * l[j * k + q];
            }
            l[i * k + j] = s / ljj;
        }
    }
    // L y = -g, then L^T p = y.
    for i in 0..k {
        let mut s = -g[i];
        for q in 0..i {
            s -= l[i * k + q] * p[q];
        }
        p[i] = s / l[i * k + i];
    }
    for i in (0..k).rev() {
        let mut s = p[i];
        for q in i + 1..k {
            s -= l[q * k + i] * p[q];
        }
        p[i] = s / l[i * k + i];
    }
    p.iter().all(|v| v.is_finite())
}

/// Smallest eigenvalue of the symmetric part of `H`, the largest eigenvalue
/// magnitude, and a unit eigenvector of the smallest; `None` if not finite.
pub(crate) fn extreme_eigen(h: &FlatHessian) -> Option<(f64, f64, Vec<f64>)> {
    let k = h.dim;
    assert_eq!(h.data.len(), k * k);
    with_workspace(k * k, |a| {
        with_dim!(k, [2, 4], d => symmetric_into(d, h, a));
        if !a.iter().all(|v| v.is_finite()) {
            return None;
        }
        if k <= JACOBI_MAX {
            with_workspace(k * k, |vecs| {
                with_dim!(k, [2, 4], d => jacobi(d, a, vecs))?;
                // Eigenvalues on the diagonal of `a`, eigenvectors as columns of `vecs`.
                let lo_idx = (0..k).min_by(|&p, &q| a[p * k + p].total_cmp(&a[q * k + q]))?;
                let big = (0..k).map(|i| a[i * k + i].abs()).fold(0.0, f64::max);
                let v = (0..k).map(|i| vecs[i * k + lo_idx]).collect();
                Some((a[lo_idx * k + lo_idx], big, v))
            })
        } else {
            let m = Mat::<f64>::from_fn(k, k, |i, j| a[i * k + j]);
            let eig = m.self_adjoint_eigen(Side::Lower).ok()?;
            let s = eig.S().column_vector();
            let lo_idx = (0..k).min_by(|&p, &q| s[p].total_cmp(&s[q]))?;
            let big = (0..k).map(|i| s[i].abs()).fold(0.0, f64::max);
            let v = (0..k).map(|i| eig.U()[(i, lo_idx)]).collect();
            Some((s[lo_idx], big, v))
        }
    })
}

/// Cyclic Jacobi on the symmetric `a` (`k x k`, row-major, overwritten: the
/// eigenvalues, unordered, end on its diagonal) with the eigenvectors as the
/// columns of `v` (`k x k`, row-major); `None` without convergence. An off-diagonal
/// entry is negligible below `eps` times the geometric mean of its diagonal pair
/// (or the norm, for a zero pair); the iteration ends after a sweep without a
/// rotation.
#[inline(always)]
fn jacobi<D: Dim>(d: D, a: &mut [f64], v: &mut [f64]) -> Option<()> {
    let k = d.get();
    let (a, v) = (&mut a[..k * k], &mut v[..k * k]);
    v.fill(0.0);
    for i in 0..k {
        v[i * k + i] = 1.0;
    }
    let tiny = f64::EPSILON * a.iter().map(|x| x * x).sum::<f64>().sqrt();
    for _sweep in 0..64 {
        let mut rotated = false;
        for p in 0..k {
            for q in p + 1..k {
                let apq = a[p * k + q];
                let (app, aqq) = (a[p * k + p], a[q * k + q]);
                let scale = (app.abs() * aqq.abs()).sqrt();
                if apq.abs() <= f64::EPSILON * scale || apq.abs() <= tiny {
                    continue;
                }
                rotated = true;
                let theta = (aqq - app) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + theta.hypot(1.0));
                let c = 1.0 / t.hypot(1.0);
                let s = t * c;
                // A <- J^T A J with the rotation in the (p, q) plane.
                for r in 0..k {
                    let (arp, arq) = (a[r * k + p], a[r * k + q]);
                    a[r * k + p] = c * arp - s * arq;
                    a[r * k + q] = s * arp + c * arq;
                }
                for r in 0..k {
                    let (apr, aqr) = (a[p * k + r], a[q * k + r]);
                    a[p * k + r] = c * apr - s * aqr;
                    a[q * k + r] = s * apr + c * aqr;
                }
                a[p * k + q] = 0.0;
                a[q * k + p] = 0.0;
                for r in 0..k {
                    let (vrp, vrq) = (v[r * k + p], v[r * k + q]);
                    v[r * k + p] = c * vrp - s * vrq;
                    v[r * k + q] = s * vrp + c * vrq;
                }
            }
        }
        if !rotated {
            return Some(());
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat(k: usize, f: impl Fn(usize, usize) -> f64) -> FlatHessian {
        FlatHessian {
            dim: k,
            data: (0..k * k).map(|p| f(p / k, p % k)).collect(),
        }
    }

    /// Jacobi against faer on seeded symmetric matrices, 1..12 dimensions.
    #[test]
    fn jacobi_matches_faer() {
        let mut rng = acld_testkit::Rng::new(1);
        let mut rnd = || rng.between(-0.5, 0.5);
        for k in 1..=12usize {
            let r: Vec<f64> = (0..k * k).map(|_| rnd()).collect();
            let h = flat(k, |i, j| r[i * k + j] + r[j * k + i]);
            let (lo, big, v) = extreme_eigen(&h).expect("jacobi");
            let m = Mat::<f64>::from_fn(k, k, |i, j| h.at(i, j));
            let s = m.self_adjoint_eigenvalues(Side::Lower).expect("faer");
            let big_ref = s.iter().map(|x| x.abs()).fold(0.0, f64::max);
            assert!(
                (lo - s[0]).abs() <= 1e-13 * big_ref,
                "k {k}: {lo} vs {}",
                s[0]
            );
            assert!((big - big_ref).abs() <= 1e-13 * big_ref);
            // H v = lo v.
            let hv = h.dot_slice(&v);
            let res: f64 = hv.iter().zip(&v).map(|(a, b)| (a - lo * b).powi(2)).sum();
            assert!(res.sqrt() <= 1e-12 * big_ref, "k {k}: residual {res:e}");
        }
    }

    #[test]
    fn newton_step_solves_and_refuses_indefinite() {
        let h = flat(3, |i, j| if i == j { 4.0 } else { 1.0 });
        let g = [1.0, -2.0, 0.5];
        let p = newton_step(&h, &g).expect("definite");
        let hp = h.dot_slice(&p);
        for (a, b) in hp.iter().zip(&g) {
            assert!((a + b).abs() < 1e-14);
        }
        let h = flat(2, |i, j| if i == j { 1.0 } else { 2.0 });
        assert!(newton_step(&h, &[1.0, 1.0]).is_none());
    }
}
