//! `exp(F h)` and the exact step integrals `int_0^h exp(F t)^T Q exp(F t) dt`, by Taylor
//! series at `h / 2^k` (where `|F| h / 2^k <= 1/8`) and `k` doublings:
//! `Phi(2 tau) = Phi(tau)^2`, `M(2 tau) = M(tau) + Phi(tau)^T M(tau) Phi(tau)`. Every term
//! decays (no `exp(-F^T h)` as in Van Loan's block form, which overflows for the stiff
//! poles of the realization).

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par};

fn max_abs(m: &Mat<f64>) -> f64 {
    let mut a = 0.0f64;
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            a = a.max(m[(i, j)].abs());
        }
    }
    a
}

/// `dst (=|+=) alpha a b`, on the calling thread (the matrices are a few hundred wide
/// at most: a parallel product's wake-ups cost more than they save).
fn mul(dst: &mut Mat<f64>, accum: Accum, a: MatRef<'_, f64>, b: MatRef<'_, f64>, alpha: f64) {
    matmul(dst.as_mut(), accum, a, b, alpha, Par::Seq);
}

/// `(exp(F h), [int_0^h exp(F t)^T Q_i exp(F t) dt])`.
pub(crate) fn propagators(f: &Mat<f64>, qs: &[&Mat<f64>], h: f64) -> (Mat<f64>, Vec<Mat<f64>>) {
    let n = f.nrows();
    let norm = (0..n)
        .map(|i| (0..n).map(|j| f[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let mut k = 0u32;
    while norm * h / 2f64.powi(k as i32) > 0.125 && k < 200 {
        k += 1;
    }
    let tau = h / 2f64.powi(k as i32);
    let ft = f.transpose().to_owned();
    let mut tmp = Mat::<f64>::zeros(n, n);
    // Phi(tau) = sum (F tau)^m / m!.
    let mut phi = Mat::<f64>::identity(n, n);
    let mut term = Mat::<f64>::identity(n, n);
    for m in 1..40 {
        mul(
            &mut tmp,
            Accum::Replace,
            f.as_ref(),
            term.as_ref(),
            tau / m as f64,
        );
        std::mem::swap(&mut term, &mut tmp);
        phi += &term;
        if max_abs(&term) < 1e-18 {
            break;
        }
    }
    // M(tau) = sum tau^(m+1)/(m+1)! S_m, S_0 = Q, S_{m+1} = F^T S_m + S_m F.
    let mut ms: Vec<Mat<f64>> = qs
        .iter()
        .map(|q| {
            let mut t = (*q).to_owned() * tau;
            let mut m = t.clone();
            let scale = max_abs(&t).max(f64::MIN_POSITIVE);
            for j in 0..40 {
                let c = tau / (j + 2) as f64;
                mul(&mut tmp, Accum::Replace, ft.as_ref(), t.as_ref(), c);
                mul(&mut tmp, Accum::Add, t.as_ref(), f.as_ref(), c);
                std::mem::swap(&mut t, &mut tmp);
                m += &t;
                if max_abs(&t) < 1e-18 * scale {
                    break;
                }
            }
            m
        })
        .collect();
    for _ in 0..k {
        for m in ms.iter_mut() {
            // M <- M + Phi^T (M Phi).
            mul(&mut tmp, Accum::Replace, m.as_ref(), phi.as_ref(), 1.0);
            mul(m, Accum::Add, phi.transpose(), tmp.as_ref(), 1.0);
        }
        mul(&mut tmp, Accum::Replace, phi.as_ref(), phi.as_ref(), 1.0);
        std::mem::swap(&mut phi, &mut tmp);
    }
    // Symmetric by construction; remove the rounding's asymmetry.
    for m in ms.iter_mut() {
        let s = (&*m + m.transpose()) * 0.5;
        *m = s;
    }
    (phi, ms)
}
