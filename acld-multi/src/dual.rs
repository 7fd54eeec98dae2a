//! The Lagrangian dual of the voltage-limited loss-factor maximization (pure Rust).
//!
//! In the scaled variables of the crate docs (`|w_k| <= 1`), weak duality gives,
//! for every `mu >= 0`,
//!
//! `max_{|w_k| <= 1} eta(w) <= g(mu) / (2 pi)`, `g(mu) = lambda_max(A - sum_k mu_k D_k, B)`,
//!
//! with `D_k = e_k e_k^T - e_n e_n^T`: on the feasible set `z^H D_k z = |w_k|^2 - 1 <= 0`.
//! `g` is convex; where its top eigenvalue is simple its gradient is
//! `dg/dmu_k = -x^H D_k x` at the `B`-normalized top eigenvector `x` and its Hessian is
//! `2 sum_{j>1} Re[(x^H D_k x_j)(x_j^H D_l x)] / (lambda_1 - lambda_j)`.
//! [`Dual`] minimizes `g` by projected Newton; at a smooth minimizer the top
//! eigenvector meets the active limits with equality, so `V = x[..n] / x[n]` is
//! feasible and attains the bound (certificate gap zero up to rounding).
//! Where the top eigenvalue is repeated at the optimum (Newton cannot reach
//! stationarity), a log-barrier path-following method on the dual SDP
//! `min t : t B - A + sum mu_k D_k >= 0, mu >= 0` yields the primal matrix `Z` of
//! the Shor relaxation on that eigenspace, whose rank is then reduced to one by
//! moving along Hermitian directions that keep `tr(BZ) = 1` and the active limits
//! (always possible with at most 3 constraints). Where Newton stalls short of its
//! tolerance with a simple top eigenvalue (rounding in `g` when `B` is
//! ill-conditioned), its clipped top eigenvector is kept if its own certificate
//! meets the gap tolerance, else the better certified of it and the barrier's
//! answer. The gap between the dual bound and the recovered (feasible) primal loss
//! factor is reported either way.
//!
//! One patch (every matrix 2x2) takes the closed form of module `one` instead (on
//! by default, [`DualSettings::one_patch_closed_form`]): the same dual, its
//! minimizer `mu*` from the maximum on `|V| = Vmax`, and the same certificate.

use crate::linalg::{col, congruence, heig_desc, jacobi_eig_desc, Whitener};
use crate::prep::Prepared;
use acld_core::control::{
    Capabilities, ControlProblem, ControlSolution, Diagnostics, SolveError, SolveOptions,
    SolveStatus, SolverWorkspace, VoltageSolver,
};
use acld_core::pencil;
use acld_direct::EigenMaximizer;
use faer::Mat;
use num_complex::Complex64 as c64;
use std::cell::RefCell;
use std::f64::consts::PI;
use thiserror::Error;

/// Settings of the [`Dual`] backend; build them with [`DualSettings::builder`].
#[derive(Clone, Debug, PartialEq)]
pub struct DualSettings {
    tolerance: f64,
    max_iterations: usize,
    gap_tolerance: f64,
    one_patch_closed_form: bool,
}

impl Default for DualSettings {
    fn default() -> Self {
        Self {
            tolerance: 1e-12,
            max_iterations: 100,
            gap_tolerance: 1e-8,
            one_patch_closed_form: true,
        }
    }
}

impl DualSettings {
    /// A builder starting from the defaults (tolerance `1e-12`, 100 iterations,
    /// gap tolerance `1e-8`, the one-patch closed form on).
    pub fn builder() -> DualSettingsBuilder {
        DualSettingsBuilder {
            settings: Self::default(),
        }
    }

    /// Stationarity tolerance: Newton stops when every active limit holds as
    /// `||V_k|^2 / Vmax_k^2 - 1| <= tolerance` and no inactive one is violated by more.
    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }

    /// Newton iterations at most (the barrier fallback has its own fixed budget).
    pub fn max_iterations(&self) -> usize {
        self.max_iterations
    }

    /// Relative certificate gap `|bound - eta| / eta` up to which the status is
    /// [`SolveStatus::Solved`]; above it the answer is [`SolveStatus::AlmostSolved`]
    /// (a gap far below 0 means the bound itself was computed inaccurately).
    pub fn gap_tolerance(&self) -> f64 {
        self.gap_tolerance
    }

    /// Whether one patch takes the closed form (no iterations; same certificate):
    /// the dual's minimizer from the maximum on `|V| = Vmax` (module `one`).
    /// Off, one patch goes through projected Newton like several patches.
    pub fn one_patch_closed_form(&self) -> bool {
        self.one_patch_closed_form
    }
}

/// Builder of [`DualSettings`]; [`build`](DualSettingsBuilder::build) validates.
#[derive(Clone, Debug)]
pub struct DualSettingsBuilder {
    settings: DualSettings,
}

impl DualSettingsBuilder {
    /// Sets the stationarity tolerance (in `(0, 1)`).
    pub fn tolerance(mut self, tolerance: f64) -> Self {
        self.settings.tolerance = tolerance;
        self
    }

    /// Sets the Newton iteration budget (at least 1).
    pub fn max_iterations(mut self, max_iterations: usize) -> Self {
        self.settings.max_iterations = max_iterations;
        self
    }

    /// Sets the relative gap tolerance for [`SolveStatus::Solved`] (in `(0, 1)`).
    pub fn gap_tolerance(mut self, gap_tolerance: f64) -> Self {
        self.settings.gap_tolerance = gap_tolerance;
        self
    }

    /// Sets whether one patch takes the closed form (default `true`).
    pub fn one_patch_closed_form(mut self, on: bool) -> Self {
        self.settings.one_patch_closed_form = on;
        self
    }

    /// Checks the values and returns the settings.
    pub fn build(self) -> Result<DualSettings, SettingsError> {
        let s = self.settings;
        if !(s.tolerance > 0.0 && s.tolerance < 1.0) {
            return Err(SettingsError::Tolerance(s.tolerance));
        }
        if s.max_iterations == 0 {
            return Err(SettingsError::MaxIterations);
        }
        if !(s.gap_tolerance > 0.0 && s.gap_tolerance < 1.0) {
            return Err(SettingsError::GapTolerance(s.gap_tolerance));
        }
        Ok(s)
    }
}

/// An invalid value given to a settings builder.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum SettingsError {
    /// The stationarity tolerance is not in `(0, 1)`.
    #[error("tolerance must be in (0, 1), got {0}")]
    Tolerance(f64),
    /// The iteration budget is zero.
    #[error("max_iterations must be at least 1")]
    MaxIterations,
    /// The gap tolerance is not in `(0, 1)`.
    #[error("gap_tolerance must be in (0, 1), got {0}")]
    GapTolerance(f64),
}

/// The Lagrangian-dual backend (`"dual"`): the loss-factor-maximizing voltages
/// (Eq. 20, critical points Eq. 22) under per-patch limits `|V_k| <= Vmax_k`,
/// with a certificate (dual bound) in [`Diagnostics::certificate_gap`].
///
/// It first computes the unconstrained maximizer (the top generalized
/// eigenvector of `(A, B)`) and returns it unchanged (`mu = 0`, gap 0) when it
/// meets the limits. For one patch everything is in closed form (no iterations,
/// no allocation before the answer is built; module `one`). Without limits
/// (`max_voltage: None`, or every limit `+inf`) it returns that unconstrained
/// maximum, or the typed errors
/// [`SolveError::AtInfinity`] / [`SolveError::NotUnique`] /
/// [`SolveError::Unbounded`]. A limit of 0 holds that patch at `V = 0`.
#[derive(Clone, Debug, Default)]
pub struct Dual {
    settings: DualSettings,
}

impl Dual {
    /// A dual backend with the given settings.
    pub fn new(settings: DualSettings) -> Self {
        Self { settings }
    }

    /// The settings in use.
    pub fn settings(&self) -> &DualSettings {
        &self.settings
    }
}

impl VoltageSolver for Dual {
    fn name(&self) -> &'static str {
        "dual"
    }

    fn capabilities(&self) -> Capabilities {
        Capabilities {
            max_patches: None,
            voltage_limits: true,
        }
    }

    fn solve_supported(
        &self,
        problem: &ControlProblem,
        options: &SolveOptions,
        ws: &mut SolverWorkspace,
    ) -> Result<ControlSolution, SolveError> {
        if !options.any_finite_limit() {
            // No active limit can exist: the eigen maximizer's answer and verdicts
            // (mu = 0, the bound is the maximum itself).
            let eigen = EigenMaximizer {
                one_patch_closed_form: self.settings.one_patch_closed_form,
            };
            let sol = eigen.solve_supported(problem, &SolveOptions::unlimited(), ws)?;
            let bound = 2.0 * PI * sol.loss_factor;
            return finish(
                problem,
                sol.voltages,
                Some(bound),
                0,
                sol.diagnostics.residual,
                "unconstrained maximum (no limits; the eigen maximizer)".into(),
                &self.settings,
            );
        }
        if self.settings.one_patch_closed_form {
            if let Some(solution) = crate::one::solve(problem, options, &self.settings)? {
                return Ok(solution);
            }
        }
        let prep = Prepared::new(problem, options)?;
        if prep.m() == 0 {
            // Every patch held at zero: the passive loss factor.
            return finish(
                problem,
                prep.voltages(&[]),
                None,
                0,
                0.0,
                if prep.fixed.is_empty() {
                    "all patches held at V = 0".into()
                } else {
                    "every limit negligible: V at the limit with the first-order best phase".into()
                },
                &self.settings,
            );
        }
        let scratch = ws
            .state::<DualScratch>()
            .c
            .take()
            .unwrap_or_else(|| Mat::zeros(0, 0));
        let df = DualFn::new(&prep, scratch)?;
        let out = solve_prepared(problem, &prep, &df, &self.settings);
        ws.state::<DualScratch>().c = Some(df.c.into_inner());
        out
    }
}

/// The dual backend's scratch in a [`SolverWorkspace`]: the matrix `C(mu)`, kept
/// from evaluation to evaluation and from solve to solve.
#[derive(Default)]
struct DualScratch {
    c: Option<Mat<c64>>,
}

/// Eigen-decomposition of `C(mu) = W^H (A - sum mu_k D_k) W`.
pub(crate) struct Eval {
    /// Eigenvalues, descending.
    pub lam: Vec<f64>,
    /// Orthonormal eigenvectors (whitened coordinates), columns in the same order.
    pub u: Mat<c64>,
}

/// The dual function of a prepared problem in whitened coordinates.
pub(crate) struct DualFn<'a> {
    pub prep: &'a Prepared,
    pub wh: Whitener,
    c0: Mat<c64>,
    /// `W^H D_k W` for each limited kept patch.
    g: Vec<Mat<c64>>,
    /// Kept-patch index of each multiplier.
    pub lim: Vec<usize>,
    /// `C(mu)`, overwritten by each evaluation.
    c: RefCell<Mat<c64>>,
}

impl<'a> DualFn<'a> {
    /// The dual function of `prep`, with `scratch` (any size) for `C(mu)`.
    pub fn new(prep: &'a Prepared, mut scratch: Mat<c64>) -> Result<Self, SolveError> {
        let wh = Whitener::new(&prep.b)?;
        let c0 = wh.whiten(&prep.a);
        let m = prep.m();
        let lim = prep.limited_indices();
        // W^H D_k W = w_k^H w_k - w_m^H w_m for the rows w_k, w_m of W (D_k has two entries).
        let w = &wh.w;
        let g = lim
            .iter()
            .map(|&k| {
                Mat::from_fn(m + 1, m + 1, |i, j| {
                    w[(k, i)].conj() * w[(k, j)] - w[(m, i)].conj() * w[(m, j)]
                })
            })
            .collect();
        scratch.resize_with(m + 1, m + 1, |_, _| c64::new(0.0, 0.0));
        Ok(Self {
            prep,
            wh,
            c0,
            g,
            lim,
            c: RefCell::new(scratch),
        })
    }

    /// Number of multipliers.
    pub fn p(&self) -> usize {
        self.lim.len()
    }

    /// Eigen-decomposition of `C(mu)`; `g(mu) = lam[0]`.
    pub fn eval(&self, mu: &[f64]) -> Result<Eval, SolveError> {
        if mu.iter().any(|m| !m.is_finite()) {
            return Err(SolveError::Failed {
                solver: "dual".into(),
                status: format!("non-finite multipliers {mu:?}"),
            });
        }
        let n1 = self.c0.nrows();
        let mut c = self.c.borrow_mut();
        c.copy_from(&self.c0);
        for (k, &mk) in mu.iter().enumerate() {
            if mk != 0.0 {
                for i in 0..n1 {
                    for j in 0..n1 {
                        c[(i, j)] -= self.g[k][(i, j)] * mk;
                    }
                }
            }
        }
        let (lam, u) = match jacobi_eig_desc(&c) {
            Some(e) => e,
            None => heig_desc(&c)?,
        };
        Ok(Eval { lam, u })
    }

    /// `U^H G_k U` for each multiplier.
    fn projected(&self, u: &Mat<c64>) -> Vec<Mat<c64>> {
        self.g.iter().map(|g| congruence(g, u)).collect()
    }

    /// The top generalized eigenvector `x = W u_1` (`x^H B x = 1`).
    pub fn top_x(&self, ev: &Eval) -> Vec<c64> {
        self.wh.unwhiten(&col(&ev.u, 0))
    }
}

/// Gradient, Hessian and stationarity residual of `g` at one point.
struct Local {
    grad: Vec<f64>,
    hess: Vec<Vec<f64>>,
    residual: f64,
}

fn local(df: &DualFn, ev: &Eval, mu: &[f64]) -> Local {
    let p = df.p();
    let n1 = ev.lam.len();
    let gp = df.projected(&ev.u);
    let grad: Vec<f64> = gp.iter().map(|q| -q[(0, 0)].re).collect();
    let mut hess = vec![vec![0.0; p]; p];
    for k in 0..p {
        for l in 0..=k {
            let mut h = 0.0;
            for j in 1..n1 {
                let d = (ev.lam[0] - ev.lam[j]).max(1e-300);
                h += 2.0 * (gp[k][(0, j)] * gp[l][(j, 0)]).re / d;
            }
            hess[k][l] = h;
            hess[l][k] = h;
        }
    }
    let x = df.top_x(ev);
    let xn2 = x[df.prep.m()].norm_sqr();
    let mut residual = 0.0f64;
    for k in 0..p {
        let r = -grad[k] / xn2.max(1e-300);
        let r = if mu[k] > 0.0 { r.abs() } else { r.max(0.0) };
        residual = residual.max(r);
    }
    Local {
        grad,
        hess,
        residual,
    }
}

/// Solves `(H + tau I) d = rhs` by Cholesky, raising `tau` until it factors.
fn solve_spd(h: &[Vec<f64>], rhs: &[f64]) -> Option<Vec<f64>> {
    let n = h.len();
    let scale = (0..n)
        .map(|i| h[i][i].abs())
        .fold(0.0, f64::max)
        .max(1e-300);
    let mut tau = 0.0;
    for _ in 0..30 {
        if let Some(d) = cholesky_solve(h, tau, rhs) {
            return Some(d);
        }
        tau = if tau == 0.0 {
            1e-14 * scale
        } else {
            tau * 10.0
        };
    }
    None
}

/// Eigenvalues of a PSD Gram matrix below this fraction of its largest are taken as
/// zero by [`solve_psd_lstsq`]: its entries carry rounding of order eps times the
/// largest, so smaller eigenvalues say nothing about the constraints.
const GRAM_RANK_TOL: f64 = 1e-12;

/// The minimum-norm least-squares solution of `H y = rhs` for a symmetric PSD `H`
/// (its pseudo-inverse, eigenvalues below [`GRAM_RANK_TOL`] of the largest dropped);
/// `None` where the eigen-decomposition fails or `H` is zero.
fn solve_psd_lstsq(h: &[Vec<f64>], rhs: &[f64]) -> Option<Vec<f64>> {
    let n = h.len();
    let hm = Mat::<f64>::from_fn(n, n, |i, j| 0.5 * (h[i][j] + h[j][i]));
    let evd = hm.self_adjoint_eigen(faer::Side::Lower).ok()?;
    let (s, u) = (evd.S().column_vector(), evd.U());
    let top = (0..n).map(|k| s[k]).fold(0.0, f64::max);
    if !(top > 0.0 && top.is_finite()) {
        return None;
    }
    let mut y = vec![0.0; n];
    for k in (0..n).filter(|&k| s[k] > GRAM_RANK_TOL * top) {
        let c = (0..n).map(|i| u[(i, k)] * rhs[i]).sum::<f64>() / s[k];
        for (i, yi) in y.iter_mut().enumerate() {
            *yi += c * u[(i, k)];
        }
    }
    y.iter().all(|v| v.is_finite()).then_some(y)
}

/// `|x_m| / |x|` of an eigenvector in the patch-scaled coordinates.
fn zn_rel(x: &[c64], m: usize) -> f64 {
    x[m].norm() / x.iter().map(|v| v.norm_sqr()).sum::<f64>().sqrt()
}

fn cholesky_solve(h: &[Vec<f64>], tau: f64, rhs: &[f64]) -> Option<Vec<f64>> {
    let n = h.len();
    let mut l = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..=i {
            let mut s = h[i][j] + if i == j { tau } else { 0.0 };
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                if !(s > 0.0) || !s.is_finite() {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    let mut y = vec![0.0; n];
    for i in 0..n {
        let mut s = rhs[i];
        for k in 0..i {
            s -= l[i][k] * y[k];
        }
        y[i] = s / l[i][i];
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        let mut s = y[i];
        for k in i + 1..n {
            s -= l[k][i] * x[k];
        }
        x[i] = s / l[i][i];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Projected Newton on `g(mu)`, `mu >= 0`. Returns `(mu, eval, residual, iterations)`.
fn newton(
    df: &DualFn,
    settings: &DualSettings,
) -> Result<(Vec<f64>, Eval, f64, usize), SolveError> {
    let p = df.p();
    let mut mu = vec![0.0; p];
    let mut ev = df.eval(&mu)?;
    let mut loc = local(df, &ev, &mu);
    let mut iters = 0;
    while loc.residual > settings.tolerance && iters < settings.max_iterations {
        iters += 1;
        let free: Vec<usize> = (0..p)
            .filter(|&k| mu[k] > 0.0 || loc.grad[k] < 0.0)
            .collect();
        let hf: Vec<Vec<f64>> = free
            .iter()
            .map(|&k| free.iter().map(|&l| loc.hess[k][l]).collect())
            .collect();
        let gf: Vec<f64> = free.iter().map(|&k| -loc.grad[k]).collect();
        let mut d = vec![0.0; p];
        match solve_spd(&hf, &gf) {
            Some(df_) => {
                for (i, &k) in free.iter().enumerate() {
                    d[k] = df_[i];
                }
            }
            None => {
                for &k in &free {
                    d[k] = -loc.grad[k];
                }
            }
        }
        if !((0..p).map(|k| d[k] * loc.grad[k]).sum::<f64>() < 0.0) {
            for &k in &free {
                d[k] = -loc.grad[k];
            }
        }
        // Trust-region-like cap: where the Hessian degenerates (a repeated top
        // eigenvalue) the Newton step can be arbitrarily long.
        let cap = 10.0 * ev.lam[0].abs().max(mu.iter().cloned().fold(1.0, f64::max));
        let len = d.iter().map(|x| x.abs()).fold(0.0, f64::max);
        if len > cap {
            for x in &mut d {
                *x *= cap / len;
            }
        }
        let g0 = ev.lam[0];
        let mut alpha = 1.0;
        let mut accepted = None;
        for _ in 0..60 {
            let trial: Vec<f64> = (0..p).map(|k| (mu[k] + alpha * d[k]).max(0.0)).collect();
            if trial == mu {
                // The step is below the resolution of mu: Newton has stalled.
                break;
            }
            let ev_t = df.eval(&trial)?;
            let dec: f64 = (0..p).map(|k| loc.grad[k] * (trial[k] - mu[k])).sum();
            let gt = ev_t.lam[0];
            if gt <= g0 + 1e-4 * dec {
                accepted = Some((trial, ev_t));
                break;
            }
            // Near the optimum the decrease drowns in rounding: accept a step
            // that does not raise g beyond rounding and improves stationarity.
            if gt <= g0 + 1e-14 * g0.abs().max(1e-300) {
                let loc_t = local(df, &ev_t, &trial);
                if loc_t.residual < 0.5 * loc.residual {
                    accepted = Some((trial, ev_t));
                    break;
                }
            }
            alpha *= 0.5;
        }
        match accepted {
            Some((trial, ev_t)) => {
                mu = trial;
                ev = ev_t;
                loc = local(df, &ev, &mu);
            }
            None => break,
        }
    }
    Ok((mu, ev, loc.residual, iters))
}

/// Result of the barrier method: multipliers and the relaxation's primal matrix
/// `Z_w = sum_j weight_j u_j u_j^H` (whitened coordinates, trace 1).
struct BarrierOut {
    mu: Vec<f64>,
    weights: Vec<f64>,
    u: Mat<c64>,
    /// Projected constraint matrices `U^H G_k U` at the final point.
    gp: Vec<Mat<c64>>,
    iterations: usize,
}

/// Log-barrier path following on the dual SDP
/// `min t : M = t I - C(mu) >= 0, mu >= 0` (whitened), barrier
/// `tau t - log det M - sum log mu_k`; on the central path `Z_w = M^{-1} / tau`
/// is primal feasible with duality gap `(n + 1 + p) / tau`.
fn barrier(df: &DualFn, mu0: &[f64]) -> Result<BarrierOut, SolveError> {
    let p = df.p();
    let ev0 = df.eval(mu0)?;
    let scale = ev0.lam[0]
        .abs()
        .max(ev0.lam.iter().map(|l| l.abs()).fold(0.0, f64::max))
        .max(1e-12);
    let mut mu: Vec<f64> = mu0.iter().map(|&m| m.max(1e-2 * scale)).collect();
    let ev = df.eval(&mu)?;
    let mut t = ev.lam[0] + 0.1 * scale;
    let nn = (ev.lam.len() + p) as f64;
    let mut tau = 1.0 / scale;
    let mut iterations = 0;
    // phi and its derivatives at (t, mu).
    let phi = |t: f64, mu: &[f64], tau: f64| -> Result<Option<(f64, Eval)>, SolveError> {
        if mu.iter().any(|&m| !(m > 0.0)) {
            return Ok(None);
        }
        let ev = df.eval(mu)?;
        if !(t - ev.lam[0] > 0.0) {
            return Ok(None);
        }
        let v = tau * t
            - ev.lam.iter().map(|l| (t - l).ln()).sum::<f64>()
            - mu.iter().map(|m| m.ln()).sum::<f64>();
        Ok(Some((v, ev)))
    };
    let Some((mut f, mut ev)) = phi(t, &mu, tau)? else {
        return Err(barrier_failed(&mu, t));
    };
    let stop = 1e-11 * scale;
    'outer: loop {
        for _ in 0..80 {
            iterations += 1;
            let n1 = ev.lam.len();
            let d: Vec<f64> = ev.lam.iter().map(|l| 1.0 / (t - l)).collect();
            let gp = df.projected(&ev.u);
            let dim = 1 + p;
            let mut grad = vec![0.0; dim];
            let mut h = vec![vec![0.0; dim]; dim];
            grad[0] = tau - d.iter().sum::<f64>();
            h[0][0] = d.iter().map(|x| x * x).sum();
            for k in 0..p {
                grad[1 + k] = -(0..n1).map(|j| d[j] * gp[k][(j, j)].re).sum::<f64>() - 1.0 / mu[k];
                let htk: f64 = (0..n1).map(|j| d[j] * d[j] * gp[k][(j, j)].re).sum();
                h[0][1 + k] = htk;
                h[1 + k][0] = htk;
                for l in 0..=k {
                    let mut s = 0.0;
                    for i in 0..n1 {
                        for j in 0..n1 {
                            s += d[i] * d[j] * (gp[k][(i, j)] * gp[l][(j, i)]).re;
                        }
                    }
                    if k == l {
                        s += 1.0 / (mu[k] * mu[k]);
                    }
                    h[1 + k][1 + l] = s;
                    h[1 + l][1 + k] = s;
                }
            }
            let rhs: Vec<f64> = grad.iter().map(|g| -g).collect();
            let Some(step) = solve_spd(&h, &rhs) else {
                break 'outer;
            };
            let dec2: f64 = -(0..dim).map(|i| grad[i] * step[i]).sum::<f64>();
            if dec2 <= 1e-12 {
                break;
            }
            let mut alpha = 1.0;
            let mut moved = false;
            for _ in 0..60 {
                let tt = t + alpha * step[0];
                let mt: Vec<f64> = (0..p).map(|k| mu[k] + alpha * step[1 + k]).collect();
                if let Some((ft, evt)) = phi(tt, &mt, tau)? {
                    if ft <= f - 0.25 * alpha * dec2 {
                        t = tt;
                        mu = mt;
                        f = ft;
                        ev = evt;
                        moved = true;
                        break;
                    }
                }
                alpha *= 0.5;
            }
            if !moved {
                break;
            }
        }
        if nn / tau <= stop {
            break;
        }
        tau *= 10.0;
        f = match phi(t, &mu, tau)? {
            Some((f, _)) => f,
            None => return Err(barrier_failed(&mu, t)),
        };
        if iterations > 2000 {
            break;
        }
    }
    let mut weights: Vec<f64> = ev.lam.iter().map(|l| 1.0 / (tau * (t - l))).collect();
    let s: f64 = weights.iter().sum();
    for w in &mut weights {
        *w /= s;
    }
    let gp = df.projected(&ev.u);
    Ok(BarrierOut {
        mu,
        weights,
        u: ev.u,
        gp,
        iterations,
    })
}

/// The barrier's point left the interior: `C(mu)` is not resolved in double
/// precision there (its eigenvalues are not finite, or `t` no longer bounds them).
fn barrier_failed(mu: &[f64], t: f64) -> SolveError {
    SolveError::Failed {
        solver: "dual".into(),
        status: format!(
            "the barrier method's point is not strictly feasible (t = {t:e}, mu = {mu:?}): \
             the dual function is not resolved in double precision at these multipliers"
        ),
    }
}

/// Hermitian trace `tr(Q D)` for `r x r` Hermitian `Q`, `D`.
fn tr_prod(q: &Mat<c64>, d: &Mat<c64>) -> f64 {
    let r = q.nrows();
    let mut s = 0.0;
    for i in 0..r {
        for j in 0..r {
            s += (q[(i, j)] * d[(j, i)]).re;
        }
    }
    s
}

/// A factor `F` (`Z = F F^H`, columns in the span of `ub`) of a PSD matrix
/// `Z = ub W ub^H` with `tr(C_i Z) = target_i` for every `C_i` in `eq`, starting
/// from `W = diag(w0)` and alternating projections onto the affine constraint
/// set (least Frobenius change) and the PSD cone. On a (nearly) repeated top
/// eigenvalue the barrier's `Z` meets the constraints only roughly; this restores them.
///
/// Within the span of `ub` the constraints may be dependent, and then (to the
/// solver's accuracy) inconsistent: a rank-one `Z` from an interior-point solver
/// with `tr(B Z) = 1` and an active limit has one free scalar for two equations.
/// The affine step is therefore the least-squares one ([`solve_psd_lstsq`]): it
/// meets what the span can meet and leaves the rest, where a plain solve of the
/// singular Gram system would step by ~1e18 and clip `Z` to zero. Should the
/// projections still end at `Z = 0`, the start `ub diag(w0) ub^H` is returned.
pub(crate) fn feasible_factor(
    ub: &Mat<c64>,
    w0: &[f64],
    eq: &[Mat<c64>],
    targets: &[f64],
) -> Result<Mat<c64>, SolveError> {
    let r = ub.ncols();
    let qs: Vec<Mat<c64>> = eq.iter().map(|c| congruence(c, ub)).collect();
    let gram: Vec<Vec<f64>> = qs
        .iter()
        .map(|qi| qs.iter().map(|qj| tr_prod(qi, qj)).collect())
        .collect();
    let mut w = Mat::from_fn(r, r, |i, j| c64::new(if i == j { w0[i] } else { 0.0 }, 0.0));
    let mut eig = heig_desc(&w)?;
    for _ in 0..200 {
        let resid: Vec<f64> = qs
            .iter()
            .zip(targets)
            .map(|(q, t)| t - tr_prod(q, &w))
            .collect();
        let scale = targets.iter().map(|t| t.abs()).fold(1.0, f64::max);
        let psd = eig.0[r - 1] >= -1e-15 * eig.0[0].abs();
        if psd && resid.iter().all(|x| x.abs() <= 1e-15 * scale) {
            break;
        }
        let Some(y) = solve_psd_lstsq(&gram, &resid) else {
            break;
        };
        for (q, yi) in qs.iter().zip(&y) {
            for i in 0..r {
                for j in 0..r {
                    w[(i, j)] += q[(i, j)] * *yi;
                }
            }
        }
        eig = heig_desc(&w)?;
        if eig.0[r - 1] < 0.0 {
            let (vals, vecs) = &eig;
            w = Mat::from_fn(r, r, |i, j| {
                (0..r)
                    .map(|l| vecs[(i, l)] * vecs[(j, l)].conj() * vals[l].max(0.0))
                    .sum::<c64>()
            });
            eig = heig_desc(&w)?;
        }
    }
    let (mut vals, mut vecs) = eig;
    if !(vals[0] > 0.0) {
        // Nothing PSD and nonzero met the constraints: keep the start.
        vals = w0.to_vec();
        vecs = Mat::identity(r, r);
    }
    let keep: Vec<usize> = (0..r).filter(|&l| vals[l] > 1e-14 * vals[0]).collect();
    let n1 = ub.nrows();
    Ok(Mat::from_fn(n1, keep.len(), |i, jj| {
        let l = keep[jj];
        (0..r).map(|a| ub[(i, a)] * vecs[(a, l)]).sum::<c64>() * vals[l].sqrt()
    }))
}

/// Reduces `Z = F F^H` (columns of `f`, whitened coordinates) to rank one while
/// keeping `tr(C Z)` for every `C` in `eq` and `tr(C Z) <= 0` for every `C` in `ineq`.
pub(crate) fn purify(mut f: Mat<c64>, mut eq: Vec<Mat<c64>>, mut ineq: Vec<Mat<c64>>) -> Mat<c64> {
    for _ in 0..50 {
        let r = f.ncols();
        if r <= 1 || r * r <= eq.len() {
            break;
        }
        let qs: Vec<Mat<c64>> = eq.iter().map(|c| congruence(c, &f)).collect();
        // Real parameterization of a Hermitian r x r matrix.
        let mut basis: Vec<Mat<c64>> = Vec::new();
        for j in 0..r {
            let mut e = Mat::<c64>::zeros(r, r);
            e[(j, j)] = c64::new(1.0, 0.0);
            basis.push(e);
            for l in j + 1..r {
                let mut e = Mat::<c64>::zeros(r, r);
                e[(j, l)] = c64::new(1.0, 0.0);
                e[(l, j)] = c64::new(1.0, 0.0);
                basis.push(e);
                let mut e = Mat::<c64>::zeros(r, r);
                e[(j, l)] = c64::new(0.0, 1.0);
                e[(l, j)] = c64::new(0.0, -1.0);
                basis.push(e);
            }
        }
        let nb = basis.len();
        let rows: Vec<Vec<f64>> = qs
            .iter()
            .map(|q| basis.iter().map(|e| tr_prod(q, e)).collect())
            .collect();
        let gram = Mat::from_fn(nb, nb, |a, b| {
            c64::new(rows.iter().map(|row| row[a] * row[b]).sum::<f64>(), 0.0)
        });
        let Ok((_, vecs)) = heig_desc(&gram) else {
            break;
        };
        let mut delta = Mat::<c64>::zeros(r, r);
        for (a, e) in basis.iter().enumerate() {
            let c = vecs[(a, nb - 1)].re;
            for i in 0..r {
                for j in 0..r {
                    delta[(i, j)] += e[(i, j)] * c;
                }
            }
        }
        let Ok((dv, _)) = heig_desc(&delta) else {
            break;
        };
        if dv[r - 1].abs() > dv[0] {
            for i in 0..r {
                for j in 0..r {
                    delta[(i, j)] = -delta[(i, j)];
                }
            }
        }
        let Ok((dv, dq)) = heig_desc(&delta) else {
            break;
        };
        if !(dv[0] > 0.0) {
            break;
        }
        let mut alpha = 1.0 / dv[0];
        let mut newly: Option<usize> = None;
        for (i, c) in ineq.iter().enumerate() {
            let q = congruence(c, &f);
            let val: f64 = (0..r).map(|j| q[(j, j)].re).sum();
            let slope = tr_prod(&q, &delta);
            // tr(C F (I - alpha Delta) F^H) = val - alpha slope must stay <= 0.
            if slope < 0.0 {
                let lim = (val / slope).max(0.0);
                if lim < alpha {
                    alpha = lim;
                    newly = Some(i);
                }
            }
        }
        let fq = Mat::from_fn(f.nrows(), r, |i, j| {
            (0..r).map(|l| f[(i, l)] * dq[(l, j)]).sum::<c64>()
        });
        let keep: Vec<(usize, f64)> = (0..r)
            .map(|j| (j, 1.0 - alpha * dv[j]))
            .filter(|&(_, s)| s > 1e-12)
            .collect();
        f = Mat::from_fn(f.nrows(), keep.len(), |i, jj| {
            let (j, s) = keep[jj];
            fq[(i, j)] * s.sqrt()
        });
        if let Some(i) = newly {
            eq.push(ineq.remove(i));
        }
    }
    f
}

/// Runs the dual method on a prepared problem and builds the solution.
fn solve_prepared(
    problem: &ControlProblem,
    prep: &Prepared,
    df: &DualFn,
    settings: &DualSettings,
) -> Result<ControlSolution, SolveError> {
    let m = prep.m();
    // Unconstrained maximizer (mu = 0): the top generalized eigenvector.
    let ev0 = df.eval(&vec![0.0; df.p()])?;
    let x0 = df.top_x(&ev0);
    let zn = zn_rel(&x0, m);
    let lam0 = ev0.lam[0];
    let last = ev0.lam[ev0.lam.len() - 1];
    let repeated =
        ev0.lam.len() > 1 && pencil::repeated(lam0, ev0.lam[1], lam0.abs().max(last.abs()));
    if !prep.any_limit() {
        // Every kept patch unlimited (the others held at 0): the verdicts of the
        // unlimited maximum.
        pencil::check_top(lam0, ev0.lam[1], lam0.abs().max(last.abs()), zn)?;
    }
    if !pencil::at_infinity(zn) && !repeated {
        let w: Vec<c64> = (0..m).map(|i| x0[i] / x0[m]).collect();
        let feasible = (0..m).all(|i| !prep.limited[i] || w[i].norm() <= 1.0);
        if feasible {
            let note = if prep.any_limit() {
                "unconstrained maximizer within the limits (mu = 0)"
            } else {
                "unconstrained maximum (no limits)"
            };
            return finish(
                problem,
                prep.voltages(&w),
                Some(lam0),
                0,
                0.0,
                note.into(),
                settings,
            );
        }
    }
    // Projected Newton on the dual function.
    let (mu, ev, residual, iters) = newton(df, settings)?;
    let bound = ev.lam[0];
    let x = df.top_x(&ev);
    let at_infinity = pencil::at_infinity(zn_rel(&x, m));
    if residual <= settings.tolerance {
        if at_infinity {
            return Err(SolveError::AtInfinity {
                sup_loss_factor: bound / (2.0 * PI),
                z_n: x[m].norm(),
            });
        }
        let w = prep.w_of_z(&x);
        let note = format!("dual optimum mu = {mu:?} (projected Newton, simple top eigenvalue)");
        return finish(
            problem,
            prep.voltages(&w),
            Some(bound),
            iters,
            residual,
            note,
            settings,
        );
    }
    // Newton stopped short of the tolerance. With a simple top eigenvalue that is
    // rounding in g (an ill-conditioned B makes C(mu) a difference of large
    // matrices): the top eigenvector clipped to the limits is kept when its own
    // certificate meets the gap tolerance, and otherwise compared with the barrier's.
    let newton_answer = if at_infinity {
        None
    } else {
        let w = prep.w_of_z(&x);
        let note = format!(
            "dual optimum mu = {mu:?} (projected Newton stalled at stationarity residual {residual:e}, \
             voltages clipped to the limits)"
        );
        let sol = finish(
            problem,
            prep.voltages(&w),
            Some(bound),
            iters,
            residual,
            note,
            settings,
        )?;
        if sol.status == SolveStatus::Solved {
            return Ok(sol);
        }
        Some(sol)
    };
    // Repeated top eigenvalue at the optimum: barrier + rank reduction.
    let bo = barrier(df, &mu)?;
    let evb = df.eval(&bo.mu)?;
    let bound = bound.min(evb.lam[0]);
    let n1 = m + 1;
    let wmax = bo.weights.iter().cloned().fold(0.0, f64::max);
    let sig: Vec<usize> = (0..n1).filter(|&j| bo.weights[j] >= 1e-7 * wmax).collect();
    let ub = Mat::from_fn(n1, sig.len(), |i, jj| bo.u[(i, sig[jj])]);
    let w0: Vec<f64> = sig.iter().map(|&j| bo.weights[j]).collect();
    let mut eq = vec![Mat::<c64>::identity(n1, n1)];
    let mut ineq = Vec::new();
    for k in 0..df.p() {
        let slack = -(0..n1)
            .map(|j| bo.weights[j] * bo.gp[k][(j, j)].re)
            .sum::<f64>();
        let gk = df.g[k].clone();
        if bo.mu[k] >= slack {
            eq.push(gk);
        } else {
            ineq.push(gk);
        }
    }
    let mut targets = vec![0.0; eq.len()];
    targets[0] = 1.0;
    let f = feasible_factor(&ub, &w0, &eq, &targets)?;
    let rank_before = f.ncols();
    let f = purify(f, eq, ineq);
    let rank_after = f.ncols();
    // The top eigenvector of Z (exactly F's column when rank one).
    let z = Mat::from_fn(n1, n1, |i, j| {
        (0..f.ncols())
            .map(|l| f[(i, l)] * f[(j, l)].conj())
            .sum::<c64>()
    });
    let (_, zu) = heig_desc(&z)?;
    let x = df.wh.unwhiten(&col(&zu, 0));
    if pencil::at_infinity(zn_rel(&x, m)) {
        return Err(SolveError::AtInfinity {
            sup_loss_factor: bound / (2.0 * PI),
            z_n: x[m].norm(),
        });
    }
    let raw: Vec<c64> = (0..m).map(|i| x[i] / x[m]).collect();
    let viol = (0..m)
        .filter(|&i| prep.limited[i])
        .map(|i| (raw[i].norm_sqr() - 1.0).max(0.0))
        .fold(0.0, f64::max);
    let w = prep.w_of_z(&x);
    let note = format!(
        "top eigenvalue repeated at the dual optimum: barrier method, Shor matrix rank {rank_before} reduced to {rank_after}; mu = {:?}",
        bo.mu
    );
    let barrier_answer = finish(
        problem,
        prep.voltages(&w),
        Some(bound),
        iters + bo.iterations,
        viol,
        note,
        settings,
    )?;
    let gap = |s: &ControlSolution| {
        s.diagnostics
            .certificate_gap
            .map_or(f64::INFINITY, f64::abs)
    };
    Ok(match newton_answer {
        Some(n) if gap(&n) < gap(&barrier_answer) => n,
        _ => barrier_answer,
    })
}

/// Builds the [`ControlSolution`]; `bound` is the dual bound `2 pi eta_max` (scaled pencil).
pub(crate) fn finish(
    problem: &ControlProblem,
    voltages: Vec<c64>,
    bound: Option<f64>,
    iterations: usize,
    residual: f64,
    note: String,
    settings: &DualSettings,
) -> Result<ControlSolution, SolveError> {
    let loss_factor = problem.loss_factor(&voltages);
    if !loss_factor.is_finite() {
        return Err(SolveError::Failed {
            solver: "dual".into(),
            status: "non-finite loss factor at the recovered voltages".into(),
        });
    }
    let gap = bound.map(|b| b / (2.0 * PI) - loss_factor);
    // A gap far below 0 is no certificate either: the bound was computed inaccurately.
    let status = match gap {
        Some(g) if g.abs() > settings.gap_tolerance * loss_factor.abs().max(1e-300) => {
            SolveStatus::AlmostSolved
        }
        _ => SolveStatus::Solved,
    };
    Ok(ControlSolution {
        voltages,
        loss_factor,
        status,
        diagnostics: Diagnostics {
            iterations,
            residual,
            certificate_gap: gap,
            note: Some(note),
        },
    })
}
