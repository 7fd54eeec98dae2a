//! Direct (non-iterative) ACLD control-voltage solvers.
//!
//! The loss factor of Eq. 20, with the dissipated energy of Eq. 19 and the
//! reference strain energy of Eq. 21, is the generalized Rayleigh quotient
//! `eta(z) = z^H A z / (2 pi z^H B z)` of the Hermitian pencil `(A, B)` with
//! `z = [V_1 .. V_n, 1]` (see [`acld_core::control`]). Its critical points
//! (Eq. 22, `d eta / dV* = 0`) are the generalized eigenvectors `A z = lambda B z`
//! scaled to `z_n = 1`, with critical loss factors `lambda / (2 pi)`.
//!
//! This crate provides
//! - [`PaperRule`] and [`paper_roots`]: the paper's single-patch quadratic (Eq. 23)
//!   and its smaller-magnitude root, as the paper applies it;
//! - [`EigenMaximizer`]: the exact global maximizer (the largest generalized
//!   eigenvalue), for any number of patches;
//! - [`critical_points`]: every critical point (all generalized eigenpairs);
//! - [`second_variation_top`]: the largest eigenvalue of the Hermitian second
//!   variation `d^2 eta / dV* dV` (Fig. 12).
//!
//! # Scale invariance
//! The entries of `A` and `B` are tiny in SI units (~1e-12 J/V^2) and the voltage
//! rows have different units from the load row. Every decision here is made on the
//! *equilibrated* pencil `As = S A S`, `Bs = S B S` with `S = diag(1/sqrt(B_ii))`,
//! so results and degeneracy verdicts are invariant under scaling `A` and `B`
//! (together or separately) and under a change of voltage unit.
//!
//! # Degenerate pencils
//! Degeneracies are typed errors, never NaN:
//! - `B` singular (smallest eigenvalue of `Bs` below [`SINGULAR_TOL`] of its largest):
//!   [`SolveError::Unbounded`];
//! - top two eigenvalues equal to [`REPEATED_TOL`]: [`SolveError::NotUnique`];
//! - top eigenvector with `|zs_n| / |zs|` below [`AT_INFINITY_TOL`] (in equilibrated
//!   coordinates): [`SolveError::AtInfinity`] with the supremum.

#![warn(missing_docs)]

use acld_core::control::{
    Capabilities, ControlProblem, ControlSolution, Diagnostics, SolveError, SolveStatus,
    VoltageSolver,
};
use faer::{Mat, Side};
use num_complex::Complex64 as c64;
use std::f64::consts::PI;

/// `B` is treated as singular when the smallest eigenvalue of the equilibrated
/// `Bs = S B S` (`S = diag(1/sqrt(B_ii))`) is below this fraction of its largest.
pub const SINGULAR_TOL: f64 = 1e-12;

/// A generalized eigenvector `zs` (equilibrated coordinates, `z = S zs`) is a
/// direction at infinity (`V = z[0..n] / z[n]` unbounded) when `|zs_n| / |zs|` is below this.
pub const AT_INFINITY_TOL: f64 = 1e-10;

/// The top two generalized eigenvalues are taken as equal (maximizer not unique)
/// when they differ by less than this fraction of the spectral radius.
pub const REPEATED_TOL: f64 = 1e-12;

/// A coefficient of the (equilibrated) Eq. 23 quadratic is taken as vanishing when
/// it is below this fraction of the reference magnitude (see [`paper_roots`]).
pub const LEADING_TOL: f64 = 1e-13;

/// Relative eigen-residual above which a direct solve reports
/// [`SolveStatus::AlmostSolved`] rather than [`SolveStatus::Solved`].
const SOLVED_RESIDUAL: f64 = 1e-8;

const ZERO: c64 = c64 { re: 0.0, im: 0.0 };
const ONE: c64 = c64 { re: 1.0, im: 0.0 };

// ---------------------------------------------------------------------------
// Input checks and small helpers
// ---------------------------------------------------------------------------

/// Checks the pencil is square, of equal sizes `n+1 >= 2`, and finite; returns `n`.
fn validate(problem: &ControlProblem, solver: &str) -> Result<usize, SolveError> {
    let (a, b) = (&problem.dissipation, &problem.reference);
    let m = a.nrows();
    if m < 2 || a.ncols() != m || b.nrows() != m || b.ncols() != m {
        return Err(SolveError::Failed {
            solver: solver.into(),
            status: format!(
                "malformed pencil: A is {}x{}, B is {}x{} (need equal square sizes n+1 >= 2)",
                a.nrows(),
                a.ncols(),
                b.nrows(),
                b.ncols()
            ),
        });
    }
    for j in 0..m {
        for i in 0..m {
            let (x, y) = (a[(i, j)], b[(i, j)]);
            if !(x.re.is_finite() && x.im.is_finite() && y.re.is_finite() && y.im.is_finite()) {
                return Err(SolveError::Failed {
                    solver: solver.into(),
                    status: format!("non-finite entry in the pencil at ({i}, {j})"),
                });
            }
        }
    }
    Ok(m - 1)
}

/// Equilibration factor `1 / sqrt(B_ii)`; a non-positive diagonal entry of the PSD
/// `B` means `B` is singular.
fn equilibration_factor(b_ii: f64) -> Result<f64, SolveError> {
    let s = 1.0 / b_ii.sqrt();
    if b_ii > 0.0 && s.is_finite() {
        Ok(s)
    } else {
        Err(SolveError::Unbounded { min_eig: 0.0 })
    }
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

/// `z^H M z` (real part) for `z = [V, 1]`, without allocating.
fn form_at(m: &Mat<c64>, v: &[c64]) -> f64 {
    let k = v.len() + 1;
    let mut s = ZERO;
    for i in 0..k {
        let mut row = ZERO;
        for j in 0..k {
            row += m[(i, j)] * z_at(v, j);
        }
        s += z_at(v, i).conj() * row;
    }
    s.re
}

/// Loss factor `z^H A z / (2 pi z^H B z)` at `z = [V, 1]` (Eq. 20), without allocating.
fn loss_factor_at(problem: &ControlProblem, v: &[c64]) -> f64 {
    form_at(&problem.dissipation, v) / (2.0 * PI * form_at(&problem.reference, v))
}

/// Relative eigen-residual `||A z - lambda B z|| / (||A||_F ||z||)` at `z = [V, 1]`.
fn relative_residual(problem: &ControlProblem, v: &[c64], lambda: f64) -> f64 {
    let (a, b) = (&problem.dissipation, &problem.reference);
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

fn status_of(residual: f64) -> SolveStatus {
    if residual <= SOLVED_RESIDUAL {
        SolveStatus::Solved
    } else {
        SolveStatus::AlmostSolved
    }
}

/// `u^H M v` for 2-vectors.
#[inline]
fn form2(u: &[c64; 2], m: &[[c64; 2]; 2], v: &[c64; 2]) -> c64 {
    let mv = [
        m[0][0] * v[0] + m[0][1] * v[1],
        m[1][0] * v[0] + m[1][1] * v[1],
    ];
    u[0].conj() * mv[0] + u[1].conj() * mv[1]
}

// ---------------------------------------------------------------------------
// The one-patch (2x2) pencil in closed form
// ---------------------------------------------------------------------------

/// The equilibrated 2x2 pencil `As = S A S`, `Bs = S B S` (Hermitian parts).
struct Equilibrated2 {
    /// `S = diag(s0, s1)`, `s_i = 1 / sqrt(B_ii)`.
    s: [f64; 2],
    /// Equilibrated `A` (Hermitian).
    a: [[c64; 2]; 2],
    /// Off-diagonal of the equilibrated `B` (its diagonal is 1).
    beta: f64,
    /// `conj(Bs_01) / |Bs_01|` (1 when `Bs_01 = 0`).
    phase: c64,
}

fn equilibrate2(problem: &ControlProblem) -> Result<Equilibrated2, SolveError> {
    let (a, b) = (&problem.dissipation, &problem.reference);
    let s = [
        equilibration_factor(b[(0, 0)].re)?,
        equilibration_factor(b[(1, 1)].re)?,
    ];
    let b01 = (b[(0, 1)] + b[(1, 0)].conj()) * (0.5 * s[0] * s[1]);
    let a01 = (a[(0, 1)] + a[(1, 0)].conj()) * (0.5 * s[0] * s[1]);
    let beta = b01.norm();
    // Eigenvalues of Bs are 1 +- |beta| (exactly, for unit diagonal).
    let ratio = (1.0 - beta) / (1.0 + beta);
    if ratio.is_nan() || ratio < SINGULAR_TOL {
        return Err(SolveError::Unbounded {
            min_eig: ratio.max(0.0),
        });
    }
    let phase = if beta > 0.0 { b01.conj() / beta } else { ONE };
    Ok(Equilibrated2 {
        s,
        a: [
            [c64::new(a[(0, 0)].re * s[0] * s[0], 0.0), a01],
            [a01.conj(), c64::new(a[(1, 1)].re * s[1] * s[1], 0.0)],
        ],
        beta,
        phase,
    })
}

/// One generalized eigenpair of the 2x2 pencil.
#[derive(Clone, Copy)]
struct Pair2 {
    /// Generalized eigenvalue `lambda = 2 pi eta`.
    lambda: f64,
    /// Eigenvector in the original coordinates, `z = S zs`.
    z: [c64; 2],
    /// `|zs_1| / |zs|` in equilibrated coordinates.
    zn_rel: f64,
}

/// Eigen-decomposition of a 2x2 Hermitian `[[c00, c01], [conj c01, c11]]`, descending,
/// free of cancellation in the gap and the eigenvectors.
fn hermitian2_eig(c00: f64, c11: f64, c01: c64) -> [(f64, [c64; 2]); 2] {
    let mean = 0.5 * (c00 + c11);
    let delta = 0.5 * (c00 - c11);
    let h = delta.hypot(c01.norm());
    let y = if h == 0.0 {
        [ONE, ZERO]
    } else if delta >= 0.0 {
        [c64::new(delta + h, 0.0), c01.conj()]
    } else {
        [c01, c64::new(h - delta, 0.0)]
    };
    let ny = (y[0].norm_sqr() + y[1].norm_sqr()).sqrt();
    let yp = [y[0] / ny, y[1] / ny];
    let ym = [-yp[1].conj(), yp[0].conj()];
    [(mean + h, yp), (mean - h, ym)]
}

/// Both generalized eigenpairs of the one-patch pencil, descending, in closed form:
/// `Bs^{-1/2}` from the exact eigenvectors `[1, +-conj(phase)]` of the unit-diagonal
/// `Bs`, then the 2x2 Hermitian eigenproblem of `C = W^H As W`. No allocation.
fn closed_form(problem: &ControlProblem) -> Result<[Pair2; 2], SolveError> {
    let eq = equilibrate2(problem)?;
    let (mu_p, mu_m) = (1.0 + eq.beta, 1.0 - eq.beta);
    let (fp, fm) = (1.0 / (2.0 * mu_p).sqrt(), 1.0 / (2.0 * mu_m).sqrt());
    let wp = [c64::new(fp, 0.0), eq.phase * fp];
    let wm = [c64::new(fm, 0.0), -eq.phase * fm];
    let c00 = form2(&wp, &eq.a, &wp).re;
    let c11 = form2(&wm, &eq.a, &wm).re;
    let c01 = form2(&wp, &eq.a, &wm);
    let eig = hermitian2_eig(c00, c11, c01);
    let pair = |(lambda, y): (f64, [c64; 2])| {
        let zs = [wp[0] * y[0] + wm[0] * y[1], wp[1] * y[0] + wm[1] * y[1]];
        let nz = (zs[0].norm_sqr() + zs[1].norm_sqr()).sqrt();
        Pair2 {
            lambda,
            z: [zs[0] * eq.s[0], zs[1] * eq.s[1]],
            zn_rel: zs[1].norm() / nz,
        }
    };
    Ok([pair(eig[0]), pair(eig[1])])
}

// ---------------------------------------------------------------------------
// The general (n+1) x (n+1) pencil
// ---------------------------------------------------------------------------

/// All generalized eigenpairs of the pencil, descending.
struct GeneralEig {
    /// Eigenvalues `lambda = 2 pi eta`, descending.
    lambdas: Vec<f64>,
    /// Eigenvectors in original coordinates `z = S zs` (one per eigenvalue).
    vectors: Vec<Vec<c64>>,
    /// `|zs_n| / |zs|` in equilibrated coordinates.
    zn_rel: Vec<f64>,
}

fn evd_failed(what: &str) -> SolveError {
    SolveError::Failed {
        solver: "eigen".into(),
        status: format!("the Hermitian eigen-decomposition of {what} did not converge"),
    }
}

/// General path: equilibrate, `Bs = U M U^H`, `W = U M^{-1/2}`, `C = W^H As W`,
/// `C = Y Theta Y^H`, `zs = W y`, `z = S zs`.
fn general(problem: &ControlProblem) -> Result<GeneralEig, SolveError> {
    let (a, b) = (&problem.dissipation, &problem.reference);
    let m = a.nrows();
    let mut s = Vec::with_capacity(m);
    for i in 0..m {
        s.push(equilibration_factor(b[(i, i)].re)?);
    }
    let herm =
        |x: &Mat<c64>, i: usize, j: usize| (x[(i, j)] + x[(j, i)].conj()) * (0.5 * s[i] * s[j]);
    let a_s = Mat::<c64>::from_fn(m, m, |i, j| herm(a, i, j));
    let b_s = Mat::<c64>::from_fn(m, m, |i, j| herm(b, i, j));
    let eb = b_s
        .self_adjoint_eigen(Side::Lower)
        .map_err(|_| evd_failed("B"))?;
    let mu: Vec<f64> = (0..m).map(|i| eb.S().column_vector()[i].re).collect();
    let (mu_min, mu_max) = (mu[0], mu[m - 1]);
    let ratio = mu_min / mu_max;
    if !(mu_max > 0.0 && ratio >= SINGULAR_TOL) {
        return Err(SolveError::Unbounded {
            min_eig: if ratio.is_finite() {
                ratio.max(0.0)
            } else {
                0.0
            },
        });
    }
    let u = eb.U();
    let w = Mat::<c64>::from_fn(m, m, |i, j| u[(i, j)] * (1.0 / mu[j].sqrt()));
    let aw = &a_s * &w;
    let c = w.adjoint() * &aw;
    let ch = Mat::<c64>::from_fn(m, m, |i, j| (c[(i, j)] + c[(j, i)].conj()) * 0.5);
    let ec = ch
        .self_adjoint_eigen(Side::Lower)
        .map_err(|_| evd_failed("B^{-1/2} A B^{-1/2}"))?;
    let y = ec.U();
    let mut lambdas = Vec::with_capacity(m);
    let mut vectors = Vec::with_capacity(m);
    let mut zn_rel = Vec::with_capacity(m);
    for k in (0..m).rev() {
        lambdas.push(ec.S().column_vector()[k].re);
        let zs: Vec<c64> = (0..m)
            .map(|i| (0..m).map(|j| w[(i, j)] * y[(j, k)]).sum::<c64>())
            .collect();
        let nz = zs.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
        zn_rel.push(zs[m - 1].norm() / nz);
        vectors.push(zs.iter().zip(&s).map(|(x, si)| x * si).collect());
    }
    Ok(GeneralEig {
        lambdas,
        vectors,
        zn_rel,
    })
}

/// Degeneracy verdicts on the top eigenpair: repeated top eigenvalue, then direction
/// at infinity. `scale` is the spectral radius.
fn check_top(l1: f64, l2: f64, scale: f64, zn_rel: f64) -> Result<(), SolveError> {
    if l1 - l2 <= REPEATED_TOL * scale {
        return Err(SolveError::NotUnique {
            loss_factor: l1 / (2.0 * PI),
        });
    }
    if zn_rel.is_nan() || zn_rel < AT_INFINITY_TOL {
        return Err(SolveError::AtInfinity {
            sup_loss_factor: l1 / (2.0 * PI),
            z_n: zn_rel,
        });
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// EigenMaximizer
// ---------------------------------------------------------------------------

/// The exact loss-factor maximizer: the generalized eigenvector of the largest
/// eigenvalue of `(A, B)`, scaled to `z_n = 1` (Eqs. 20 and 22; any patch count).
///
/// For one patch a closed form of the 2x2 pencil is used (no allocation beyond the
/// result) unless `one_patch_closed_form` is false; for `n >= 2` (or when forced) the
/// equilibrated pencil is reduced with an eigen-decomposition of `B` and
/// `B^{-1/2} A B^{-1/2}` is diagonalised with faer.
///
/// `Diagnostics::residual` is `||A z - lambda B z|| / (||A||_F ||z||)` at `z = [V, 1]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EigenMaximizer {
    /// Use the 2x2 closed form for one patch (default `true`).
    pub one_patch_closed_form: bool,
}

impl Default for EigenMaximizer {
    fn default() -> Self {
        Self::new()
    }
}

impl EigenMaximizer {
    /// The default maximizer (closed form for one patch).
    pub const fn new() -> Self {
        Self {
            one_patch_closed_form: true,
        }
    }

    /// A maximizer that always takes the general `n`-patch path.
    pub const fn general() -> Self {
        Self {
            one_patch_closed_form: false,
        }
    }
}

impl VoltageSolver for EigenMaximizer {
    fn name(&self) -> &'static str {
        "eigen"
    }

    fn capabilities(&self) -> Capabilities {
        Capabilities {
            max_patches: None,
            voltage_limits: false,
        }
    }

    fn solve(&self, problem: &ControlProblem) -> Result<ControlSolution, SolveError> {
        let n = validate(problem, self.name())?;
        problem.check_supported(self)?;
        let (voltages, lambda) = if n == 1 && self.one_patch_closed_form {
            let [p1, p2] = closed_form(problem)?;
            let scale = p1.lambda.abs().max(p2.lambda.abs());
            check_top(p1.lambda, p2.lambda, scale, p1.zn_rel)?;
            (vec![p1.z[0] / p1.z[1]], p1.lambda)
        } else {
            let g = general(problem)?;
            let scale = g.lambdas[0].abs().max(g.lambdas[n].abs());
            check_top(g.lambdas[0], g.lambdas[1], scale, g.zn_rel[0])?;
            let z = &g.vectors[0];
            (z[..n].iter().map(|x| x / z[n]).collect(), g.lambdas[0])
        };
        let residual = relative_residual(problem, &voltages, lambda);
        let loss_factor = loss_factor_at(problem, &voltages);
        Ok(ControlSolution {
            voltages,
            loss_factor,
            status: status_of(residual),
            diagnostics: Diagnostics {
                iterations: 0,
                residual,
                certificate_gap: None,
                note: None,
            },
        })
    }
}

// ---------------------------------------------------------------------------
// critical_points
// ---------------------------------------------------------------------------

/// One critical point of the loss factor: a generalized eigenpair `A z = lambda B z`
/// (Eq. 22 with Eqs. 19 and 21).
#[derive(Clone, Debug, PartialEq)]
pub struct CriticalPoint {
    /// Critical loss factor `lambda / (2 pi)` (Eq. 20).
    pub loss_factor: f64,
    /// Generalized eigenvalue `lambda` (= `2 pi` times the loss factor).
    pub eigenvalue: f64,
    /// `V = z[0..n] / z[n]`; `None` when the direction is at infinity
    /// (`|zs_n| / |zs| <` [`AT_INFINITY_TOL`] in equilibrated coordinates).
    pub voltages: Option<Vec<c64>>,
    /// The eigenvector `z` (original coordinates, `B`-normalised: `z^H B z = 1`).
    pub eigenvector: Vec<c64>,
    /// `|zs_n| / |zs|` in equilibrated coordinates (0 for a direction at infinity).
    pub z_n: f64,
}

/// All critical points of the loss factor (all generalized eigenpairs of `(A, B)`),
/// sorted by loss factor, descending. The first is the global maximum and the last
/// the global minimum (over `z`, including directions at infinity).
///
/// Errors: [`SolveError::Unbounded`] when `B` is (numerically) singular,
/// [`SolveError::Failed`] for a malformed or non-finite pencil.
pub fn critical_points(problem: &ControlProblem) -> Result<Vec<CriticalPoint>, SolveError> {
    let n = validate(problem, "eigen")?;
    let point = |lambda: f64, z: Vec<c64>, zn_rel: f64| CriticalPoint {
        loss_factor: lambda / (2.0 * PI),
        eigenvalue: lambda,
        voltages: (zn_rel >= AT_INFINITY_TOL).then(|| z[..n].iter().map(|x| x / z[n]).collect()),
        eigenvector: z,
        z_n: zn_rel,
    };
    if n == 1 {
        Ok(closed_form(problem)?
            .iter()
            .map(|p| point(p.lambda, p.z.to_vec(), p.zn_rel))
            .collect())
    } else {
        let g = general(problem)?;
        Ok(g.lambdas
            .into_iter()
            .zip(g.vectors)
            .zip(g.zn_rel)
            .map(|((l, z), r)| point(l, z, r))
            .collect())
    }
}

// ---------------------------------------------------------------------------
// second_variation_top
// ---------------------------------------------------------------------------

/// Largest eigenvalue of the Hermitian second variation `d^2 eta / dV* dV`
/// ([`ControlProblem::second_variation`], the test of Fig. 12 and the remark after
/// Eq. 23). For one patch it is the real scalar `d^2 eta / dV* dV`.
///
/// Negative at the (strict) maximum; positive at the one-patch minimum. Returns
/// `+inf` where the second variation is not finite (`z^H B z = 0` at `v`).
pub fn second_variation_top(problem: &ControlProblem, v: &[c64]) -> f64 {
    let n = problem.n_patches();
    if n == 1 {
        // The per-point case: no allocation.
        let mut h = [c64::new(0.0, 0.0)];
        problem.second_variation_into(v, &mut h);
        let h = h[0];
        return if h.re.is_finite() && h.im.is_finite() {
            h.re
        } else {
            f64::INFINITY
        };
    }
    let h = problem.second_variation(v);
    let finite = h
        .iter()
        .flatten()
        .all(|x| x.re.is_finite() && x.im.is_finite());
    if n == 0 || !finite {
        return f64::INFINITY;
    }
    let hm = Mat::<c64>::from_fn(n, n, |i, j| (h[i][j] + h[j][i].conj()) * 0.5);
    match hm.self_adjoint_eigenvalues(Side::Lower) {
        Ok(ev) => ev[n - 1],
        Err(_) => f64::INFINITY,
    }
}

// ---------------------------------------------------------------------------
// The paper's rule (Eq. 23)
// ---------------------------------------------------------------------------

/// One root of the paper's quadratic (Eq. 23).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PaperRoot {
    /// A finite critical voltage and its loss factor (Eq. 20).
    Finite {
        /// The critical voltage `V_con` (V).
        voltage: c64,
        /// The loss factor at `V_con`.
        loss_factor: f64,
    },
    /// The root at infinity (vanishing leading coefficient): `z = [1, 0]` is a
    /// critical direction and the loss factor tends to `A_00 / (2 pi B_00)` as `|V|` grows.
    AtInfinity {
        /// The limit `DE_Q / (2 pi SE_Q)` of the loss factor as `|V| -> inf`.
        loss_factor: f64,
    },
}

impl PaperRoot {
    /// The (limiting) loss factor at this root.
    pub fn loss_factor(&self) -> f64 {
        match *self {
            PaperRoot::Finite { loss_factor, .. } | PaperRoot::AtInfinity { loss_factor } => {
                loss_factor
            }
        }
    }

    /// `|V|`, `+inf` for the root at infinity.
    pub fn magnitude(&self) -> f64 {
        match *self {
            PaperRoot::Finite { voltage, .. } => voltage.norm(),
            PaperRoot::AtInfinity { .. } => f64::INFINITY,
        }
    }
}

/// Both roots of the paper's single-patch quadratic (Eq. 23) and the one it applies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperRoots {
    /// `[c2, c1, c0]` of `c2 V^2 + c1 V + c0 = 0` as written in Eq. 23:
    /// `c2 = SE_S DE_Q - DE_S SE_Q`, `c1 = SE_P DE_Q + SE_S DE_T - DE_P SE_Q - DE_S SE_T`,
    /// `c0 = SE_P DE_T - DE_P SE_T`, with `DE_Q = A00, DE_T = A01, DE_S = A10, DE_P = A11`
    /// (Eq. 19) and the same for `SE_*` from `B` (Eq. 21).
    pub coefficients: [c64; 3],
    /// The two roots.
    pub roots: [PaperRoot; 2],
    /// Index in `roots` of the root the paper applies: the smaller magnitude.
    pub applied: usize,
}

impl PaperRoots {
    /// The root the paper applies.
    pub fn applied_root(&self) -> &PaperRoot {
        &self.roots[self.applied]
    }

    /// The other root.
    pub fn other_root(&self) -> &PaperRoot {
        &self.roots[1 - self.applied]
    }

    /// Whether the applied root gives the larger of the two critical loss factors.
    pub fn applied_is_maximum(&self) -> bool {
        self.applied_root().loss_factor() >= self.other_root().loss_factor()
    }
}

/// Solves the paper's quadratic (Eq. 23) for one patch.
///
/// The coefficients are formed from the entries as written; the roots are found for
/// the equilibrated variable `W = V / sigma`, `sigma = sqrt(B_11 / B_00)`, with the
/// numerically stable formula `q = -(c1 + sign sqrt(c1^2 - 4 c2 c0)) / 2`,
/// `W = q / c2, c0 / q` (the sign taken so that `|q|` is largest). A leading
/// coefficient below [`LEADING_TOL`] of the others gives one finite root `-c0 / c1`
/// and one [`PaperRoot::AtInfinity`].
///
/// Errors: [`SolveError::Unsupported`] for more than one patch, [`SolveError::Unbounded`]
/// for a singular `B`, [`SolveError::NotUnique`] when all coefficients vanish (`A`
/// proportional to `B`: every voltage is critical).
pub fn paper_roots(problem: &ControlProblem) -> Result<PaperRoots, SolveError> {
    let n = validate(problem, "paper")?;
    if n != 1 {
        return Err(SolveError::Unsupported {
            solver: "paper".into(),
            reason: format!("Eq. 23 is the single-patch quadratic, the layout has {n} patches"),
        });
    }
    let eq = equilibrate2(problem)?;
    let (a, b) = (&problem.dissipation, &problem.reference);
    let (de_q, de_t, de_s, de_p) = (a[(0, 0)], a[(0, 1)], a[(1, 0)], a[(1, 1)]);
    let (se_q, se_t, se_s, se_p) = (b[(0, 0)], b[(0, 1)], b[(1, 0)], b[(1, 1)]);
    let coefficients = [
        se_s * de_q - de_s * se_q,
        se_p * de_q + se_s * de_t - de_p * se_q - de_s * se_t,
        se_p * de_t - de_p * se_t,
    ];
    let terms = [
        (se_s * de_q).norm() + (de_s * se_q).norm(),
        (se_p * de_q).norm() + (se_s * de_t).norm() + (de_p * se_q).norm() + (de_s * se_t).norm(),
        (se_p * de_t).norm() + (de_p * se_t).norm(),
    ];
    // V = sigma W with sigma = s0 / s1 = sqrt(B11 / B00).
    let sigma = eq.s[0] / eq.s[1];
    let pow = [sigma * sigma, sigma, 1.0];
    let c: [c64; 3] = std::array::from_fn(|k| coefficients[k] * pow[k]);
    let t_max = (0..3).map(|k| terms[k] * pow[k]).fold(0.0, f64::max);
    let c_max = c.iter().map(|x| x.norm()).fold(0.0, f64::max);
    let limit_at_infinity = eq.a[0][0].re / (2.0 * PI);
    if c_max.is_nan() || c_max <= LEADING_TOL * t_max {
        // A proportional to B: eta is constant.
        return Err(SolveError::NotUnique {
            loss_factor: limit_at_infinity,
        });
    }
    let c: [c64; 3] = std::array::from_fn(|k| c[k] / c_max);
    let finite = |w: c64| {
        let voltage = w * sigma;
        PaperRoot::Finite {
            voltage,
            loss_factor: loss_factor_at(problem, &[voltage]),
        }
    };
    let at_inf = PaperRoot::AtInfinity {
        loss_factor: limit_at_infinity,
    };
    let roots = if c[0].norm() <= LEADING_TOL * c[1].norm().max(c[2].norm()) {
        if c[1].norm() <= LEADING_TOL * c[2].norm() {
            [at_inf, at_inf]
        } else {
            [finite(-c[2] / c[1]), at_inf]
        }
    } else {
        let mut d = (c[1] * c[1] - c[0] * c[2] * 4.0).sqrt();
        if (c[1].conj() * d).re < 0.0 {
            d = -d;
        }
        let q = -(c[1] + d) * 0.5;
        if q == ZERO {
            [finite(ZERO), finite(ZERO)]
        } else {
            [finite(q / c[0]), finite(c[2] / q)]
        }
    };
    let applied = if roots[1].magnitude() < roots[0].magnitude() {
        1
    } else {
        0
    };
    Ok(PaperRoots {
        coefficients,
        roots,
        applied,
    })
}

/// The paper's rule (Eq. 23, single patch): of the two roots of the quadratic, the
/// one of smaller magnitude, with its loss factor (Eq. 20). The note says whether it
/// is the maximum or the minimum of the two critical loss factors (it need not be
/// the maximum; compare [`EigenMaximizer`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PaperRule;

impl VoltageSolver for PaperRule {
    fn name(&self) -> &'static str {
        "paper"
    }

    fn capabilities(&self) -> Capabilities {
        Capabilities {
            max_patches: Some(1),
            voltage_limits: false,
        }
    }

    fn solve(&self, problem: &ControlProblem) -> Result<ControlSolution, SolveError> {
        validate(problem, self.name())?;
        problem.check_supported(self)?;
        let roots = paper_roots(problem)?;
        let (voltage, loss_factor) = match *roots.applied_root() {
            PaperRoot::Finite {
                voltage,
                loss_factor,
            } => (voltage, loss_factor),
            PaperRoot::AtInfinity { loss_factor } => {
                return Err(SolveError::AtInfinity {
                    sup_loss_factor: loss_factor,
                    z_n: 0.0,
                })
            }
        };
        let kind = if roots.applied_is_maximum() {
            "maximum"
        } else {
            "minimum"
        };
        let other = match *roots.other_root() {
            PaperRoot::Finite {
                voltage,
                loss_factor,
            } => format!(
                "V = {:.6e}{:+.6e}i V, eta = {:.6e}",
                voltage.re, voltage.im, loss_factor
            ),
            PaperRoot::AtInfinity { loss_factor } => {
                format!("at infinity, eta -> {loss_factor:.6e}")
            }
        };
        let note = format!(
            "paper's rule (Eq. 23): smaller-magnitude root |V| = {:.6e} V gives the {kind} \
             of the two critical loss factors (other root: {other})",
            voltage.norm()
        );
        let voltages = vec![voltage];
        let residual = relative_residual(problem, &voltages, 2.0 * PI * loss_factor);
        Ok(ControlSolution {
            voltages,
            loss_factor,
            status: status_of(residual),
            diagnostics: Diagnostics {
                iterations: 0,
                residual,
                certificate_gap: None,
                note: Some(note),
            },
        })
    }
}

#[cfg(test)]
mod tests;
