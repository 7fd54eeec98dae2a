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
//! # Scale invariance and degenerate pencils
//! The linear algebra (equilibration, whitening, the 2x2 closed form) and the
//! verdicts with their tolerances are those of [`acld_core::pencil`], shared with
//! the other backends: results and verdicts are invariant under scaling `A` and `B`
//! and under a change of voltage unit, and degeneracies are typed errors, never NaN
//! ([`SolveError::Unbounded`], [`SolveError::NotUnique`], [`SolveError::AtInfinity`]).

#![warn(missing_docs)]

use acld_core::control::{
    Capabilities, ControlProblem, ControlSolution, Diagnostics, SolveError, SolveOptions,
    SolveStatus, SolverWorkspace, VoltageSolver,
};
use acld_core::pencil::{self, geig2, m2, relative_residual};
use faer::{Mat, Side};
use num_complex::Complex64 as c64;
use std::f64::consts::PI;

pub use acld_core::pencil::{AT_INFINITY_TOL, REPEATED_TOL, SINGULAR_TOL};

/// A coefficient of the (equilibrated) Eq. 23 quadratic is taken as vanishing when
/// it is below this fraction of the reference magnitude (see [`paper_roots`]).
pub const LEADING_TOL: f64 = 1e-13;

/// Relative eigen-residual above which a direct solve reports
/// [`SolveStatus::AlmostSolved`] rather than [`SolveStatus::Solved`].
const SOLVED_RESIDUAL: f64 = 1e-8;

const ZERO: c64 = c64 { re: 0.0, im: 0.0 };

// ---------------------------------------------------------------------------
// Small helpers
// ---------------------------------------------------------------------------

/// Validates the pencil alone (no options); returns `n`.
fn validate(problem: &ControlProblem, solver: &str) -> Result<usize, SolveError> {
    pencil::validate(problem, &SolveOptions::unlimited(), solver)
}

/// Loss factor `z^H A z / (2 pi z^H B z)` at `z = [V, 1]` (Eq. 20), without allocating.
fn loss_factor_at(problem: &ControlProblem, v: &[c64]) -> f64 {
    pencil::loss_factor_at(&problem.dissipation, &problem.reference, v)
}

fn residual_at(problem: &ControlProblem, v: &[c64], lambda: f64) -> f64 {
    relative_residual(&problem.dissipation, &problem.reference, v, lambda)
}

fn status_of(residual: f64) -> SolveStatus {
    if residual <= SOLVED_RESIDUAL {
        SolveStatus::Solved
    } else {
        SolveStatus::AlmostSolved
    }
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

    fn solve_supported(
        &self,
        problem: &ControlProblem,
        _options: &SolveOptions,
        _ws: &mut SolverWorkspace,
    ) -> Result<ControlSolution, SolveError> {
        let (voltages, lambda) = pencil::maximize(problem, self.one_patch_closed_form)?;
        let residual = residual_at(problem, &voltages, lambda);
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
        voltages: (!pencil::at_infinity(zn_rel)).then(|| z[..n].iter().map(|x| x / z[n]).collect()),
        eigenvector: z,
        z_n: zn_rel,
    };
    if n == 1 {
        let e = geig2(&m2(&problem.dissipation), &m2(&problem.reference))?;
        Ok((0..2)
            .map(|k| point(e.lambda[k], e.x[k].to_vec(), e.zn_rel[k]))
            .collect())
    } else {
        let g = pencil::general_eig(&problem.dissipation, &problem.reference)?;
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
    let (a, b) = (&problem.dissipation, &problem.reference);
    // The equilibration S = diag(s0, s1) and the singularity verdict of the 2x2 closed form.
    let (ah, bh) = (m2(a), m2(b));
    geig2(&ah, &bh)?;
    let s = [1.0 / bh[0][0].re.sqrt(), 1.0 / bh[1][1].re.sqrt()];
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
    let sigma = s[0] / s[1];
    let pow = [sigma * sigma, sigma, 1.0];
    let c: [c64; 3] = std::array::from_fn(|k| coefficients[k] * pow[k]);
    let t_max = (0..3).map(|k| terms[k] * pow[k]).fold(0.0, f64::max);
    let c_max = c.iter().map(|x| x.norm()).fold(0.0, f64::max);
    let limit_at_infinity = ah[0][0].re * s[0] * s[0] / (2.0 * PI);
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

    fn solve_supported(
        &self,
        problem: &ControlProblem,
        _options: &SolveOptions,
        _ws: &mut SolverWorkspace,
    ) -> Result<ControlSolution, SolveError> {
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
        let residual = residual_at(problem, &voltages, 2.0 * PI * loss_factor);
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
