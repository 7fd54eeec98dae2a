//! The element frequency-domain solve to the exact solution of its stored data: dense
//! LU of `D = K_e - omega^2 M + sum_k G_k(j omega) K_G^k`, then iterative refinement
//! with the residual in double-double arithmetic from the stored entries of `K_e`,
//! `M`, `K_G^k` and `G_k` (each product exact, nothing rounded to `D`'s entries). At
//! 48 elements of order 8 the dynamic stiffness near the first resonance is sensitive
//! to the rounding of its own assembly (`K_e` and `omega^2 M` nearly cancel in the
//! lowest mode) at the 1e-8 level, so a plain double solve is no reference there.

use acld_core::Model;
use faer::linalg::solvers::Solve;
use faer::Mat;
use num_complex::Complex64 as c64;

/// A double-double number `hi + lo`.
#[derive(Clone, Copy)]
struct Dd(f64, f64);

fn two_sum(a: f64, b: f64) -> Dd {
    let s = a + b;
    let bb = s - a;
    Dd(s, (a - (s - bb)) + (b - bb))
}

fn quick(s: f64, e: f64) -> Dd {
    let h = s + e;
    Dd(h, e - (h - s))
}

impl Dd {
    fn add(self, o: Dd) -> Dd {
        let s = two_sum(self.0, o.0);
        quick(s.0, s.1 + self.1 + o.1)
    }
    /// `self * d`, exact to double-double.
    fn mul(self, d: f64) -> Dd {
        let p = self.0 * d;
        let e = self.0.mul_add(d, -p);
        quick(p, e + self.1 * d)
    }
    fn from_prod(a: f64, b: f64) -> Dd {
        let p = a * b;
        Dd(p, a.mul_add(b, -p))
    }
    fn neg(self) -> Dd {
        Dd(-self.0, -self.1)
    }
}

/// `[q per volt on each patch | q per load]` of `model` (finite elements, `ghm` moduli
/// `g[k]` already evaluated at `j omega`) at `omega`, refined until the correction is
/// below 1e-17 of the solution (at most 8 rounds).
pub fn exact_element_transfer(model: &Model, moduli: &[c64], omega: f64) -> Mat<c64> {
    let fe = model.elements().expect("a finite-element model");
    let (mass, stiff) = (fe.mass.to_dense(), fe.stiffness.to_dense());
    let shear: Vec<Mat<f64>> = fe.shear.iter().map(|b| b.to_dense()).collect();
    let n = model.n_dof();
    let np = model.n_patches();
    let d = Mat::from_fn(n, n, |i, j| {
        let mut v = c64::new(stiff[(i, j)] - omega * omega * mass[(i, j)], 0.0);
        for (k, g) in moduli.iter().enumerate() {
            v += g * shear[k][(i, j)];
        }
        v
    });
    let rhs = Mat::from_fn(n, np + 1, |i, j| {
        if j < np {
            c64::new(fe.control[j][i], 0.0)
        } else {
            fe.load[i]
        }
    });
    let lu = d.partial_piv_lu();
    let mut x = lu.solve(&rhs);
    for _ in 0..8 {
        // r = b - D x, every product and sum in double-double.
        let r = Mat::from_fn(n, np + 1, |i, c| {
            let b = rhs[(i, c)];
            let (mut re, mut im) = (Dd(b.re, 0.0), Dd(b.im, 0.0));
            for j in 0..n {
                let xj = x[(j, c)];
                let (k, m) = (stiff[(i, j)], mass[(i, j)]);
                if k != 0.0 {
                    re = re.add(Dd::from_prod(k, xj.re).neg());
                    im = im.add(Dd::from_prod(k, xj.im).neg());
                }
                if m != 0.0 {
                    re = re.add(Dd::from_prod(m, xj.re).mul(omega).mul(omega));
                    im = im.add(Dd::from_prod(m, xj.im).mul(omega).mul(omega));
                }
                for (kk, g) in moduli.iter().enumerate() {
                    let s = shear[kk][(i, j)];
                    if s != 0.0 {
                        let (sr, si) = (Dd::from_prod(s, xj.re), Dd::from_prod(s, xj.im));
                        // (g_re + j g_im)(sr + j si)
                        re = re.add(sr.mul(g.re).neg()).add(si.mul(g.im));
                        im = im.add(si.mul(g.re).neg()).add(sr.mul(g.im).neg());
                    }
                }
            }
            c64::new(re.0 + re.1, im.0 + im.1)
        });
        let dx = lu.solve(&r);
        x += &dx;
        let (mut a, mut b) = (0.0f64, 0.0f64);
        for j in 0..x.ncols() {
            for i in 0..n {
                a = a.max(dx[(i, j)].norm());
                b = b.max(x[(i, j)].norm());
            }
        }
        if a <= 1e-17 * b {
            break;
        }
    }
    x
}

/// The worst column's relative 2-norm difference of `a` from `b`.
pub fn relative_difference(a: &Mat<c64>, b: &Mat<c64>) -> f64 {
    let mut worst = 0.0f64;
    for j in 0..b.ncols() {
        let (mut num, mut den) = (0.0, 0.0);
        for i in 0..b.nrows() {
            num += (a[(i, j)] - b[(i, j)]).norm_sqr();
            den += b[(i, j)].norm_sqr();
        }
        worst = worst.max((num / den).sqrt());
    }
    worst
}
