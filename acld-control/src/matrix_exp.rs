//! `exp(F h)` and the exact step integrals `int_0^h exp(F t)^T Q exp(F t) dt`, by Taylor
//! series at `h / 2^k` (where `|F| h / 2^k <= 1/8`) and `k` doublings:
//! `Phi(2 tau) = Phi(tau)^2`, `M(2 tau) = M(tau) + Phi(tau)^T M(tau) Phi(tau)`. Every term
//! decays (no `exp(-F^T h)` as in Van Loan's block form, which overflows for the stiff
//! poles of the realization).
//!
//! A form that only couples the dynamic states `x` (the first `nx`) with the tail `t`
//! (the load's generator and the held voltages, which `x` does not drive: `F_tx = 0`),
//! such as the load's work, keeps `M_xx = 0` exactly in every term and doubling; it is
//! carried as its `M_xt`, `M_tt` blocks (`nx^2 nt` a product instead of `2 nz^3`).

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

/// The `x`-`t` and `t`-`t` blocks of a form with `M_xx = 0` (see the module's note).
struct Cross {
    xt: Mat<f64>,
    tt: Mat<f64>,
}

fn block(m: &Mat<f64>, r0: usize, r1: usize, c0: usize, c1: usize) -> Mat<f64> {
    Mat::from_fn(r1 - r0, c1 - c0, |i, j| m[(r0 + i, c0 + j)])
}

/// `a^T b` of small dense blocks.
fn tmul(a: &Mat<f64>, b: &Mat<f64>) -> Mat<f64> {
    let mut c = Mat::<f64>::zeros(a.ncols(), b.ncols());
    mul(&mut c, Accum::Replace, a.transpose(), b.as_ref(), 1.0);
    c
}

fn nmul(a: &Mat<f64>, b: &Mat<f64>) -> Mat<f64> {
    let mut c = Mat::<f64>::zeros(a.nrows(), b.ncols());
    mul(&mut c, Accum::Replace, a.as_ref(), b.as_ref(), 1.0);
    c
}

/// `(exp(F h), [int_0^h exp(F t)^T Q_i exp(F t) dt])`; `nx` the dynamic states (the
/// rows `nx..` of `F` must not depend on them for a form to be carried by blocks).
pub(crate) fn propagators(
    f: &Mat<f64>,
    qs: &[&Mat<f64>],
    h: f64,
    nx: usize,
) -> (Mat<f64>, Vec<Mat<f64>>) {
    let n = f.nrows();
    let tail_free = nx < n && (0..nx).all(|j| (nx..n).all(|i| f[(i, j)] == 0.0));
    let is_cross = |q: &Mat<f64>| tail_free && (0..nx).all(|j| (0..nx).all(|i| q[(i, j)] == 0.0));
    let (fxx, fxt, ftt) = (
        block(f, 0, nx, 0, nx),
        block(f, 0, nx, nx, n),
        block(f, nx, n, nx, n),
    );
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
    let cross_taylor = |q: &Mat<f64>| -> Cross {
        // S_xt <- Fxx^T S_xt + S_xt Ftt, S_tt <- Fxt^T S_xt + Ftt^T S_tt + S_xt^T Fxt + S_tt Ftt.
        let (mut sxt, mut stt) = (block(q, 0, nx, nx, n) * tau, block(q, nx, n, nx, n) * tau);
        let (mut mxt, mut mtt) = (sxt.clone(), stt.clone());
        let scale = max_abs(&sxt).max(max_abs(&stt)).max(f64::MIN_POSITIVE);
        for j in 0..40 {
            let c = tau / (j + 2) as f64;
            let nxt = (tmul(&fxx, &sxt) + nmul(&sxt, &ftt)) * c;
            let a = tmul(&fxt, &sxt);
            let ntt = (&a + a.transpose() + tmul(&ftt, &stt) + nmul(&stt, &ftt)) * c;
            sxt = nxt;
            stt = ntt;
            mxt += &sxt;
            mtt += &stt;
            if max_abs(&sxt).max(max_abs(&stt)) < 1e-18 * scale {
                break;
            }
        }
        Cross { xt: mxt, tt: mtt }
    };
    let mut crosses: Vec<Option<Cross>> = qs
        .iter()
        .map(|q| is_cross(q).then(|| cross_taylor(q)))
        .collect();
    let mut ms: Vec<Mat<f64>> = qs
        .iter()
        .zip(&crosses)
        .map(|(q, c)| {
            if c.is_some() {
                return Mat::<f64>::zeros(0, 0);
            }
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
        for c in crosses.iter_mut().flatten() {
            // M_xt += Pxx^T Y, M_tt += Pxt^T Y + (Pxt^T Y)^T + Ptt^T M_tt Ptt, Y = M_xt Ptt.
            let (pxx, pxt, ptt) = (
                block(&phi, 0, nx, 0, nx),
                block(&phi, 0, nx, nx, n),
                block(&phi, nx, n, nx, n),
            );
            let y = nmul(&c.xt, &ptt);
            let a = tmul(&pxt, &y);
            let b = tmul(&ptt, &nmul(&c.tt, &ptt));
            c.xt += tmul(&pxx, &y);
            c.tt += &a + a.transpose() + b;
        }
        for m in ms.iter_mut().filter(|m| m.nrows() > 0) {
            // M <- M + Phi^T (M Phi).
            mul(&mut tmp, Accum::Replace, m.as_ref(), phi.as_ref(), 1.0);
            mul(m, Accum::Add, phi.transpose(), tmp.as_ref(), 1.0);
        }
        mul(&mut tmp, Accum::Replace, phi.as_ref(), phi.as_ref(), 1.0);
        std::mem::swap(&mut phi, &mut tmp);
    }
    for (m, c) in ms.iter_mut().zip(&crosses) {
        if let Some(c) = c {
            *m = Mat::from_fn(n, n, |i, j| match (i < nx, j < nx) {
                (true, true) => 0.0,
                (true, false) => c.xt[(i, j - nx)],
                (false, true) => c.xt[(j, i - nx)],
                (false, false) => c.tt[(i - nx, j - nx)],
            });
        }
    }
    // Symmetric by construction; remove the rounding's asymmetry.
    for m in ms.iter_mut() {
        let s = (&*m + m.transpose()) * 0.5;
        *m = s;
    }
    (phi, ms)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The block path of a form with `M_xx = 0` against the full products (`nx = n`
    /// turns the blocks off), on a stiff `F` with a generator tail: to 1e-13 of the
    /// largest entry.
    #[test]
    fn cross_forms_by_blocks_equal_the_full_products() {
        let (nx, n) = (7, 10);
        let f = Mat::from_fn(n, n, |i, j| match (i < nx, j < nx) {
            (true, true) if i == j => -(1.0 + 300.0 * i as f64),
            (true, true) => {
                ((i * 7 + j * 3) % 5) as f64 - 2.0 + if j == i + 1 { 900.0 } else { 0.0 }
            }
            (true, false) => ((i + 2 * j) % 3) as f64 - 1.0,
            (false, true) => 0.0,
            (false, false) => match (i - nx, j - nx) {
                (0, 1) => 60.0,
                (1, 0) => -60.0,
                _ => 0.0,
            },
        });
        let q = Mat::from_fn(n, n, |i, j| match (i < nx, j < nx) {
            (true, true) => 0.0,
            (false, false) => 0.0,
            (true, false) => (i + j) as f64 * 0.1,
            (false, true) => (i + j) as f64 * 0.1,
        });
        let full = Mat::from_fn(n, n, |i, j| if i == j { 1.0 } else { 0.0 });
        let (p1, m1) = propagators(&f, &[&q, &full], 0.01, nx);
        let (p2, m2) = propagators(&f, &[&q, &full], 0.01, n);
        for (a, b) in [(&p1, &p2), (&m1[0], &m2[0]), (&m1[1], &m2[1])] {
            let scale = max_abs(b);
            let d = max_abs(&(a - b));
            assert!(d <= 1e-13 * scale, "{d:e} of {scale:e}");
        }
        assert!(max_abs(&m1[0]) > 0.0);
    }
}
