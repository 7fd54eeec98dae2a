//! One patch in closed form: the [`Dual`](crate::Dual) backend's path when the
//! problem has a single patch (every matrix 2x2), free of iterations and of heap
//! allocation until the solution is built.
//!
//! In the scaled variables of the crate docs (`z = [w, 1]`, `|w| <= 1` when
//! limited, `A` and `B` the Hermitian parts divided by `tr B`):
//!
//! * **Unconstrained maximizer.** The critical points of the loss factor (Eq. 20)
//!   are the generalized eigenvectors of `(A, B)` (`docs/model.md` section 8; for one
//!   patch, the two roots of Eq. 23), the maximum the top one. Both pairs come
//!   from the exact eigenvectors `[1, +-p] / sqrt 2` of the equilibrated
//!   `S B S = [[1, beta], [conj beta, 1]]` (`S = diag(1 / sqrt(B_ii))`,
//!   `p = conj beta / |beta|`, eigenvalues `1 +- |beta|`) and a 2x2 Hermitian
//!   eigenproblem ([`heig2`]). The verdicts (singular `B`, repeated top
//!   eigenvalue, direction at infinity) use the thresholds of the general path.
//! * **Active limit** (the unconstrained maximizer has `|w| > 1`). `eta` has no
//!   other local maximum in the `w` plane (its only critical points are the two
//!   eigenvectors, the other being the global minimum), so the maximum over the
//!   disc lies on the circle `|w| = 1`. There `w = e^{i theta}` and
//!   `z^H A z = alpha_A + <u_A, w>` with `alpha_A = A_00 + A_11`, `u_A = 2 A_01`
//!   and `<u, w> = Re(u conj w)` (likewise for `B`): a ratio of two sinusoids. Its
//!   maximum `lambda*` (`= 2 pi eta`) is the root of
//!   `alpha_A - lambda alpha_B + |u_A - lambda u_B| = 0`, strictly decreasing in
//!   `lambda` because `alpha_B > |u_B|` (`B` definite): the larger root of
//!   `c2 lambda^2 - 2 c1 lambda + c0 = 0` with `c2 = alpha_B^2 - |u_B|^2`,
//!   `c1 = alpha_A alpha_B - <u_A, u_B>`, `c0 = alpha_A^2 - |u_A|^2`, attained at
//!   `w* = (u_A - lambda* u_B) / |u_A - lambda* u_B|`. The discriminant is taken as
//!   `c1^2 - c0 c2 = |alpha_B u_A - alpha_A u_B|^2 - (u_A x u_B)^2` (Lagrange's
//!   identity), which is exactly 0 where `eta` is constant on the circle.
//! * **The certificate.** `lambda*` is the dual's minimum and `mu*` its
//!   minimizer: with `P = lambda* B_00 - A_00 + mu`, `R = lambda* B_11 - A_11 - mu`
//!   and `Q = lambda* B_01 - A_01`, the choice `P = R = |Q|`, i.e.
//!   `mu* = |Q| - (lambda* B_00 - A_00)`, makes `lambda* B - A + mu* D`
//!   (`D = diag(1, -1)`) PSD and singular, so `g(mu*) = lambda_max(A - mu* D, B) =
//!   lambda*`. The reported bound is `g` evaluated independently (closed-form
//!   generalized eigenvalue) at `max(mu*, 0)`, an upper bound for any `mu >= 0` by
//!   weak duality; the gap is that bound over `2 pi` minus `eta` of the returned
//!   voltage on the original matrices, as in the general path. The residual is the
//!   dual stationarity `||x_0|^2 / |x_1|^2 - 1|` of the top eigenvector at `mu`.
//! * **Tiny limits.** `mu* D` then dominates the `V` direction: the bottom
//!   eigenvalue of `(A - mu* D, B)` is huge and negative, and the top one, from
//!   the whitened eigenproblem, would carry an error of eps times it. It is
//!   polished on `det(A - lambda B) = 0` evaluated from the entries, and its
//!   eigenvector taken as the null vector of the better conditioned row.

use crate::dual::{finish, DualSettings};
use crate::linalg::{heig2, B_SINGULAR};
use crate::prep::{limit, patch_scale, validate};
use acld_core::control::{ControlProblem, ControlSolution, SolveError};
use faer::Mat;
use num_complex::Complex64 as c64;
use std::f64::consts::PI;

/// A 2x2 complex matrix, row-major.
pub(crate) type M2 = [[c64; 2]; 2];

/// The top two generalized eigenvalues are taken as equal below this fraction of
/// the top one (as in the general path).
const REPEATED: f64 = 1e-10;

/// The top eigenvector is a direction at infinity below this `|z_n| / |z|` (as in
/// the general path).
const AT_INFINITY: f64 = 1e-10;

/// The scaled one-patch pencil: `V = scale w`, Hermitian parts of `A` and `B`
/// times `s_i s_j / tr B` (the scaling of [`Prepared`](crate::prep::Prepared)).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Pencil2 {
    /// Scaled dissipation form.
    pub a: M2,
    /// Scaled reference form (`tr b = 1`).
    pub b: M2,
    /// `V = scale * w`.
    pub scale: f64,
    /// Whether the limit `|w| <= 1` applies.
    pub limited: bool,
}

/// Hermitian part of a 2x2 `faer` matrix.
pub(crate) fn m2(m: &Mat<c64>) -> M2 {
    scaled(m, [1.0, 1.0], 1.0)
}

/// Hermitian part of a 2x2 `faer` matrix times `s_i s_j / tr`.
fn scaled(m: &Mat<c64>, s: [f64; 2], tr: f64) -> M2 {
    let m01 = (m[(0, 1)] + m[(1, 0)].conj()) * (0.5 * s[0] * s[1] / tr);
    [
        [c64::new(m[(0, 0)].re * s[0] * s[0] / tr, 0.0), m01],
        [m01.conj(), c64::new(m[(1, 1)].re / tr, 0.0)],
    ]
}

impl Pencil2 {
    /// The scaled pencil of a one-patch problem, after the same checks as the
    /// general path; `None` for several patches, or a limit of 0 (the patch is
    /// then held at `V = 0`, which the general path does).
    pub fn new(problem: &ControlProblem, solver: &str) -> Result<Option<Self>, SolveError> {
        if problem.dissipation.nrows() != 2 {
            return Ok(None);
        }
        validate(problem, solver)?;
        let vmax = limit(problem, 0);
        if !(vmax > 0.0) {
            return Ok(None);
        }
        let s = [patch_scale(problem, 0), 1.0];
        let b0 = &problem.reference;
        let tr = b0[(0, 0)].re * s[0] * s[0] + b0[(1, 1)].re;
        if !(tr > 0.0) {
            return Err(SolveError::Unbounded { min_eig: 0.0 });
        }
        Ok(Some(Self {
            a: scaled(&problem.dissipation, s, tr),
            b: scaled(b0, s, tr),
            scale: s[0],
            limited: vmax.is_finite(),
        }))
    }
}

/// `u^H M v` for 2-vectors.
fn form2(u: &[c64; 2], m: &M2, v: &[c64; 2]) -> c64 {
    let mv = [
        m[0][0] * v[0] + m[0][1] * v[1],
        m[1][0] * v[0] + m[1][1] * v[1],
    ];
    u[0].conj() * mv[0] + u[1].conj() * mv[1]
}

/// `|beta| = |B_01| / sqrt(B_00 B_11)` of a positive definite 2x2 Hermitian `B`
/// with the factors `S = diag(1 / sqrt(B_ii))`; [`SolveError::Unbounded`] when `B`
/// is singular, judged on the equilibrated `S B S` (eigenvalues `1 +- |beta|`).
fn equilibrate(b: &M2) -> Result<([f64; 2], f64), SolveError> {
    let (b00, b11) = (b[0][0].re, b[1][1].re);
    let d = [1.0 / b00.sqrt(), 1.0 / b11.sqrt()];
    if !(b00 > 0.0 && b11 > 0.0 && d[0].is_finite() && d[1].is_finite()) {
        return Err(SolveError::Unbounded { min_eig: 0.0 });
    }
    let beta = b[0][1].norm() * d[0] * d[1];
    let ratio = (1.0 - beta) / (1.0 + beta);
    if !(ratio > B_SINGULAR) {
        return Err(SolveError::Unbounded {
            min_eig: ratio.max(0.0),
        });
    }
    Ok((d, beta))
}

/// Both generalized eigenpairs of the 2x2 Hermitian pencil `(A, B)`, `B` positive
/// definite: eigenvalues descending and `B`-orthonormal eigenvectors (`x[k]` is
/// the k-th, `x^H B x = I`). [`SolveError::Unbounded`] when `B` is singular.
pub(crate) fn geig2(a: &M2, b: &M2) -> Result<([f64; 2], [[c64; 2]; 2]), SolveError> {
    let (d, beta) = equilibrate(b)?;
    let p = if beta > 0.0 {
        b[0][1].conj() / b[0][1].norm()
    } else {
        c64::new(1.0, 0.0)
    };
    // W = S [q+ / sqrt(1 + |beta|), q- / sqrt(1 - |beta|)], q+- = [1, +-p] / sqrt 2.
    let (fp, fm) = (
        1.0 / (2.0 * (1.0 + beta)).sqrt(),
        1.0 / (2.0 * (1.0 - beta)).sqrt(),
    );
    let wp = [c64::new(d[0] * fp, 0.0), p * (d[1] * fp)];
    let wm = [c64::new(d[0] * fm, 0.0), -p * (d[1] * fm)];
    let (lam, y) = heig2(
        form2(&wp, a, &wp).re,
        form2(&wm, a, &wm).re,
        form2(&wp, a, &wm),
    );
    let x = |y: [c64; 2]| [wp[0] * y[0] + wm[0] * y[1], wp[1] * y[0] + wm[1] * y[1]];
    let (mut lam, mut top) = (lam, x(y[0]));
    // The whitened eigenpairs carry an absolute error of order eps max|lambda|.
    // Where the bottom eigenvalue dominates (a tiny limit: the multiplier's term in
    // the V direction), that is coarse for the top pair, which is then polished on
    // the characteristic polynomial and its null vector, evaluated from the entries.
    if lam[1].abs() > 16.0 * lam[0].abs() {
        lam[0] = polish_top(a, b, lam[0]);
        if let Some(v) = null_vector(a, b, lam[0]) {
            top = v;
        }
    }
    Ok((lam, [top, x(y[1])]))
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
        if !(fn_.abs() < f.abs()) {
            break;
        }
        (lam, f, df) = (next, fn_, dfn);
    }
    lam
}

/// The maximum of the Rayleigh quotient of `(A, B)` on the circle `|w| = 1`,
/// `z = [w, 1]`: `(lambda*, w*)` (module docs). `B` must have passed [`equilibrate`].
pub(crate) fn circle_max(a: &M2, b: &M2) -> (f64, c64) {
    let (alpha_a, alpha_b) = (a[0][0].re + a[1][1].re, b[0][0].re + b[1][1].re);
    let (ua, ub) = (a[0][1] * 2.0, b[0][1] * 2.0);
    let (b00, b11) = (b[0][0].re, b[1][1].re);
    // c2 = (B_00 - B_11)^2 + 4 det B, det B from |beta| as in the singularity verdict.
    let beta = b[0][1].norm() / (b00 * b11).sqrt();
    let c2 = (b00 - b11).powi(2) + 4.0 * b00 * b11 * ((1.0 - beta) * (1.0 + beta));
    let c1 = alpha_a * alpha_b - (ua * ub.conj()).re;
    let c0 = alpha_a * alpha_a - ua.norm_sqr();
    let v = (ua * alpha_b - ub * alpha_a).norm();
    let cross = (ua.conj() * ub).im.abs();
    let sq = ((v - cross) * (v + cross)).max(0.0).sqrt();
    // The larger root, without cancellation.
    let lam = if c1 >= 0.0 {
        (c1 + sq) / c2
    } else {
        c0 / (c1 - sq)
    };
    let g = ua - ub * lam;
    // Where g vanishes eta is constant on the circle: every phase is optimal.
    let w = if g.norm() > 0.0 {
        g / g.norm()
    } else {
        c64::new(1.0, 0.0)
    };
    (lam, w)
}

/// The dual minimizer `mu*` for the circle maximum `lambda`: with
/// `P = lambda B_00 - A_00 + mu`, `R = lambda B_11 - A_11 - mu` and
/// `Q = lambda B_01 - A_01`, the optimum has `P = R = |Q|`, so
/// `mu* = |Q| - (lambda B_00 - A_00) = (lambda B_11 - A_11) - |Q|`. Of the two
/// forms the one whose diagonal difference cancels less: a tiny limit leaves
/// `lambda B_11 - A_11` a small difference of large numbers (and a huge one
/// `lambda B_00 - A_00`), while `|Q|` has no cancellation there.
fn multiplier(a: &M2, b: &M2, lam: f64) -> f64 {
    let q = (b[0][1] * lam - a[0][1]).norm();
    let size0 = lam.abs() * b[0][0].re + a[0][0].re.abs();
    let size1 = lam.abs() * b[1][1].re + a[1][1].re.abs();
    if size0 <= size1 {
        q - (lam * b[0][0].re - a[0][0].re)
    } else {
        (lam * b[1][1].re - a[1][1].re) - q
    }
}

/// Whether the top two eigenvalues coincide (general-path threshold).
fn repeated(lam: &[f64; 2]) -> bool {
    lam[0] - lam[1] <= REPEATED * lam[0].abs().max(1e-300)
}

/// The one-patch dual (module docs); `None` when the problem is not a one-patch
/// problem with a positive limit (the caller takes the general path).
pub(crate) fn solve(
    problem: &ControlProblem,
    settings: &DualSettings,
) -> Result<Option<ControlSolution>, SolveError> {
    let Some(p) = Pencil2::new(problem, "dual")? else {
        return Ok(None);
    };
    let (lam, x) = geig2(&p.a, &p.b)?;
    let top = x[0];
    let zn = top[1].norm() / top[0].norm().hypot(top[1].norm());
    let rep = repeated(&lam);
    if !p.limited {
        if !(zn > AT_INFINITY) {
            return Err(SolveError::AtInfinity {
                sup_loss_factor: lam[0] / (2.0 * PI),
                z_n: zn,
            });
        }
        if rep {
            return Err(SolveError::NotUnique {
                loss_factor: lam[0] / (2.0 * PI),
            });
        }
    }
    if zn > AT_INFINITY && !rep {
        let w = top[0] / top[1];
        if !p.limited || w.norm() <= 1.0 {
            let note = if p.limited {
                "unconstrained maximizer within the limits (mu = 0)"
            } else {
                "unconstrained maximum (no limits)"
            };
            return finish(
                problem,
                vec![w * p.scale],
                Some(lam[0]),
                0,
                0.0,
                note.into(),
                settings,
            )
            .map(Some);
        }
    }
    // The limit is active: the maximum on |w| = 1, and the dual bound at mu*.
    let (lam_c, w) = circle_max(&p.a, &p.b);
    let (a, b) = (&p.a, &p.b);
    let mu_star = multiplier(a, b, lam_c);
    // Rounding can leave mu* just below 0 where the limit is (nearly) at the
    // unconstrained optimum; g(0) is a valid bound there too.
    let mu = mu_star.max(0.0);
    let shifted = [[a[0][0] - mu, a[0][1]], [a[1][0], a[1][1] + mu]];
    let (lam_mu, x_mu) = geig2(&shifted, b)?;
    // Dual stationarity at mu: the top eigenvector meets the limit, |x_0|^2 = |x_1|^2
    // (undefined where the top eigenvalue is repeated: every phase is then optimal).
    let (residual, how) = if repeated(&lam_mu) {
        (0.0, "top eigenvalue repeated at mu, every phase optimal")
    } else {
        let (x0, x1) = (x_mu[0][0].norm_sqr(), x_mu[0][1].norm_sqr());
        let r = (x0 - x1) / x1.max(1e-300);
        (
            if mu > 0.0 { r.abs() } else { r.max(0.0) },
            "simple top eigenvalue",
        )
    };
    let note = format!("dual optimum mu = [{mu:e}] (one patch, closed form on |V| = Vmax; {how})");
    finish(
        problem,
        vec![w * p.scale],
        Some(lam_mu[0]),
        0,
        residual,
        note,
        settings,
    )
    .map(Some)
}
