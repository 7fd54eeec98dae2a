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
//!   eigenproblem ([`geig2`], shared with the eigen maximizer). The verdicts
//!   (singular `B`, repeated top eigenvalue, direction at infinity) are those of
//!   [`acld_core::pencil`].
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
use crate::prep::patch_scale;
use acld_core::control::{ControlProblem, ControlSolution, SolveError, SolveOptions};
use acld_core::pencil;
pub(crate) use acld_core::pencil::{geig2, m2, M2};
use faer::Mat;
use num_complex::Complex64 as c64;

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
    pub fn new(
        problem: &ControlProblem,
        options: &SolveOptions,
    ) -> Result<Option<Self>, SolveError> {
        if problem.dissipation.nrows() != 2 {
            return Ok(None);
        }
        let vmax = options.limit(0);
        if !(vmax > 0.0) || crate::prep::is_negligible(problem, 0, vmax) {
            // Held at 0 or at a negligible limit: the general path's reduction.
            return Ok(None);
        }
        let s = [patch_scale(problem, options, 0), 1.0];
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

/// The maximum of the Rayleigh quotient of `(A, B)` on the circle `|w| = 1`,
/// `z = [w, 1]`: `(lambda*, w*)` (module docs). `B` must have passed [`geig2`].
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

/// Whether the top two eigenvalues coincide ([`pencil::repeated`], relative to the spectral radius).
fn repeated(lam: &[f64; 2]) -> bool {
    pencil::repeated(lam[0], lam[1], lam[0].abs().max(lam[1].abs()))
}

/// The one-patch dual (module docs); `None` when the problem is not a one-patch
/// problem with a positive limit (the caller takes the general path).
pub(crate) fn solve(
    problem: &ControlProblem,
    options: &SolveOptions,
    settings: &DualSettings,
) -> Result<Option<ControlSolution>, SolveError> {
    let Some(p) = Pencil2::new(problem, options)? else {
        return Ok(None);
    };
    let e = geig2(&p.a, &p.b)?;
    let (lam, top) = (e.lambda, e.x[0]);
    let zn = e.zn_rel[0];
    // An unlimited problem is the eigen maximizer's (see `Dual`).
    debug_assert!(p.limited, "one::solve takes a limited patch");
    if !pencil::at_infinity(zn) && !repeated(&lam) {
        let w = top[0] / top[1];
        if w.norm() <= 1.0 {
            let note = "unconstrained maximizer within the limits (mu = 0)";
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
    let e_mu = geig2(&shifted, b)?;
    let (lam_mu, x_mu) = (e_mu.lambda, e_mu.x);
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
