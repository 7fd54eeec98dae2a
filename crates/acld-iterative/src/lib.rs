//! Globalized Newton on the coupled multi-patch stationarity system (Eq. 22).
//!
//! The loss factor `eta(V) = z^H A z / (2 pi z^H B z)`, `z = [V_1 .. V_n, 1]`
//! (Eq. 20), is maximized over the `2n` real unknowns
//! `x = [Re V_1 .. Re V_n, Im V_1 .. Im V_n]`. Its stationarity condition
//! `d eta / d V* = 0` is Eq. 22 (for `n` patches a coupled system of complex
//! cubics in `V` and `V*`; for one patch it reduces to the quadratic Eq. 23).
//! [`Newton`] minimizes `f = -eta` with argmin's trust-region method and the
//! Steihaug-CG subproblem, using the exact Hessian from Wirtinger calculus
//! ([`LossFactorObjective`]); the trust region handles the indefinite Hessian met
//! on the way from the passive start, so the iteration climbs to the maximum
//! instead of stopping at a saddle, and a final second-order check certifies it.
//!
//! ```no_run
//! use acld_core::control::VoltageSolver;
//! use acld_iterative::{Newton, NewtonSettings};
//! # fn demo(problem: &acld_core::control::ControlProblem) -> Result<(), Box<dyn std::error::Error>> {
//! let solver = Newton::new(NewtonSettings::builder().tolerance(1e-12).build()?);
//! let sol = solver.solve(problem)?;
//! println!("eta = {} after {} iterations", sol.loss_factor, sol.diagnostics.iterations);
//! # Ok(()) }
//! ```

#![warn(missing_docs)]

mod guarded;
mod objective;
mod settings;

pub use objective::{LossFactorObjective, Wirtinger};
pub use settings::{NewtonSettings, NewtonSettingsBuilder, SettingsError};

use acld_core::control::{
    Capabilities, ControlProblem, ControlSolution, Diagnostics, SolveError, SolveStatus,
    VoltageSolver,
};
use argmin::core::{CostFunction, Executor, Gradient, Hessian, State};
use faer::{Mat, Side};
use guarded::{norm, residual, GuardedTrustRegion};
use num_complex::Complex64 as c64;
use std::f64::consts::PI;

/// Name under which [`Newton`] registers (`--solver newton`).
pub const NAME: &str = "newton";

/// Trust-region Newton (argmin `TrustRegion` + `Steihaug`, exact Hessian) on the
/// Eq. 22 stationarity system; any patch count, no voltage limits.
///
/// # Scaling
/// argmin works on a normalized problem: with `s_k = sqrt(B_nn / B_kk)` and
/// `S = diag(s_1 .. s_n, 1)`, the unknowns are `u_k = V_k / s_k` (the voltage at
/// which patch `k` alone carries the passive reference energy), the forms are
/// `B~ = S B S / B_nn` (unit diagonal) and `A~ = S A S / (B_nn rho)` with
/// `rho = ||S A S||_F / ||S B S||_F`, so that `eta = rho r~(u) / (2 pi)`. The
/// normalized problem is unchanged by scaling `A` or `B` by constants or by a change
/// of voltage unit per patch, so tolerances are scale-free.
///
/// # Stopping rule
/// The residual is `||grad_u r~|| (1 + ||u||^2)`: the Euclidean norm of the real
/// gradient of the normalized Rayleigh quotient in the normalized unknowns
/// (`||grad_u r~|| = 2 pi ||2 S dEta/dV*|| / rho`, Eq. 22), times `1 + ||u||^2`,
/// which bounds the gradient norm in the Fubini-Study metric of the projective space
/// of `z` and keeps iterates drifting towards a maximizer at infinity (`z_n = 0`,
/// where the affine gradient decays like `||u||^-3`) from passing as converged.
/// `Solved` when it is at most [`NewtonSettings::tolerance`] (default `1e-12`),
/// `AlmostSolved` when at most [`NewtonSettings::reduced_tolerance`] (default
/// `1e-8`); it is reported in [`Diagnostics::residual`]. Iterates with
/// `||u|| > 1e4 (1 + ||u_0||)` at the end of an unconverged run, or `> 1e8` at a
/// converged one, give [`SolveError::AtInfinity`].
///
/// # Second-order check
/// Every critical point of a generalized Rayleigh quotient other than the top
/// eigenvector is a saddle or a minimum, so a critical point at which the Hessian of
/// `-r~` is positive semi-definite is the global maximum. A saddle is escaped along
/// its direction of ascent (at most [`NewtonSettings::max_restarts`] times).
#[derive(Clone, Debug, Default)]
pub struct Newton {
    settings: NewtonSettings,
}

/// The normalized problem and its scales (see [`Newton`]).
struct Normalized {
    objective: LossFactorObjective,
    /// Voltage scales `s_k` (V per normalized unit).
    scale: Vec<f64>,
    /// `eta = rho r~ / (2 pi)`.
    rho: f64,
}

/// One run of the argmin executor.
struct Attempt {
    x: Vec<f64>,
    grad_norm: f64,
    iterations: usize,
    newton_steps: usize,
    reason: String,
}

impl Newton {
    /// A solver with the given settings.
    pub fn new(settings: NewtonSettings) -> Self {
        Self { settings }
    }

    /// The settings in use.
    pub fn settings(&self) -> &NewtonSettings {
        &self.settings
    }

    fn normalize(problem: &ControlProblem) -> Result<Normalized, SolveError> {
        let (a, b) = (&problem.dissipation, &problem.reference);
        let m = a.nrows();
        let n = m - 1;
        let finite = |x: &Mat<c64>| {
            (0..m).all(|i| (0..m).all(|j| x[(i, j)].re.is_finite() && x[(i, j)].im.is_finite()))
        };
        if !finite(a) || !finite(b) {
            return Err(SolveError::Failed {
                solver: NAME.into(),
                status: "the forms A or B contain non-finite entries".into(),
            });
        }
        let bnn = b[(n, n)].re;
        let max_diag = (0..m).map(|i| b[(i, i)].re.abs()).fold(0.0, f64::max);
        if (0..m).any(|i| b[(i, i)].re <= 0.0) || max_diag == 0.0 {
            let min = (0..m).map(|i| b[(i, i)].re).fold(f64::INFINITY, f64::min);
            return Err(SolveError::Unbounded {
                min_eig: if max_diag > 0.0 {
                    min.min(0.0) / max_diag
                } else {
                    0.0
                },
            });
        }
        let scale: Vec<f64> = (0..n).map(|k| (bnn / b[(k, k)].re).sqrt()).collect();
        let s = |i: usize| if i < n { scale[i] } else { 1.0 };
        // Hermitian parts, scaled.
        let sas = Mat::<c64>::from_fn(m, m, |i, j| {
            (a[(i, j)] + a[(j, i)].conj()) * (0.5 * s(i) * s(j))
        });
        let sbs = Mat::<c64>::from_fn(m, m, |i, j| {
            (b[(i, j)] + b[(j, i)].conj()) * (0.5 * s(i) * s(j))
        });
        let bt = Mat::<c64>::from_fn(m, m, |i, j| sbs[(i, j)] / bnn);
        let eig = bt
            .self_adjoint_eigenvalues(Side::Lower)
            .map_err(|e| SolveError::Failed {
                solver: NAME.into(),
                status: format!("eigenvalues of the normalized B failed: {e:?}"),
            })?;
        let (lo, hi) = (eig[0], eig[m - 1]);
        if lo.is_nan() || lo <= 1e-13 * hi {
            return Err(SolveError::Unbounded { min_eig: lo / hi });
        }
        let rho = sas.norm_l2() / sbs.norm_l2();
        let at = Mat::<c64>::from_fn(m, m, |i, j| {
            if rho > 0.0 {
                sas[(i, j)] / (bnn * rho)
            } else {
                c64::new(0.0, 0.0)
            }
        });
        Ok(Normalized {
            objective: LossFactorObjective::new(at, bt),
            scale,
            rho,
        })
    }

    fn attempt(
        &self,
        objective: &LossFactorObjective,
        x0: Vec<f64>,
        radius: f64,
    ) -> Result<Attempt, String> {
        let st = &self.settings;
        let solver = GuardedTrustRegion::new(x0.len(), st.tolerance, radius, st.max_radius)
            .map_err(|e| e.to_string())?;
        let res = Executor::new(objective.clone(), solver)
            .configure(|s| s.param(x0).max_iters(st.max_iter as u64))
            .run()
            .map_err(|e| e.to_string())?;
        let state = &res.state;
        let x = state.get_param().cloned().ok_or("no final parameter")?;
        let grad_norm = state
            .get_gradient()
            .map(|g| residual(&x, g))
            .unwrap_or(f64::INFINITY);
        Ok(Attempt {
            x,
            grad_norm,
            iterations: state.get_iter() as usize,
            newton_steps: res.solver.newton_steps,
            reason: state
                .get_termination_reason()
                .map_or_else(|| "not terminated".to_string(), |r| r.text().to_string()),
        })
    }

    /// Smallest and largest-magnitude eigenvalue of the Hessian of `f = -r~`, and
    /// the eigenvector of the smallest.
    fn curvature(objective: &LossFactorObjective, x: &[f64]) -> Option<(f64, f64, Vec<f64>)> {
        let h = objective.hessian(&x.to_vec()).ok()?;
        let m = x.len();
        let hm = Mat::<f64>::from_fn(m, m, |i, j| 0.5 * (h[i][j] + h[j][i]));
        let eig = hm.self_adjoint_eigen(Side::Lower).ok()?;
        let s = eig.S().column_vector();
        let lo = s[0];
        let big = (0..m).map(|i| s[i].abs()).fold(0.0, f64::max);
        let v = (0..m).map(|i| eig.U()[(i, 0)]).collect();
        Some((lo, big, v))
    }

    /// A point below the saddle `x` along `±v` (so the monotone trust region
    /// cannot return to it).
    fn escape(objective: &LossFactorObjective, x: &[f64], v: &[f64]) -> Vec<f64> {
        let f0 = objective.cost(&x.to_vec()).unwrap_or(f64::INFINITY);
        let mut t = norm(x).max(1.0);
        let mut best = x.to_vec();
        for _ in 0..60 {
            let mut cand = Vec::new();
            for sign in [1.0, -1.0] {
                let y: Vec<f64> = x.iter().zip(v).map(|(a, b)| a + sign * t * b).collect();
                let f = objective.cost(&y).unwrap_or(f64::INFINITY);
                cand.push((f, y));
            }
            cand.sort_by(|p, q| p.0.total_cmp(&q.0));
            let (f, y) = cand.swap_remove(0);
            best = y;
            if f < f0 {
                break;
            }
            t *= 0.5;
        }
        best
    }
}

impl VoltageSolver for Newton {
    fn name(&self) -> &'static str {
        NAME
    }

    fn capabilities(&self) -> Capabilities {
        Capabilities {
            max_patches: None,
            voltage_limits: false,
        }
    }

    /// Maximizes `eta` (Eq. 20) by solving Eq. 22 from `problem.start` (else the
    /// passive `V = 0`); see [`Newton`] for scaling, stopping and certification.
    fn solve(&self, problem: &ControlProblem) -> Result<ControlSolution, SolveError> {
        problem.check_supported(self)?;
        let n = problem.n_patches();
        let start: Vec<c64> = match &problem.start {
            Some(v) if v.len() == n && v.iter().all(|c| c.re.is_finite() && c.im.is_finite()) => {
                v.clone()
            }
            Some(v) => {
                return Err(SolveError::Failed {
                    solver: NAME.into(),
                    status: format!("start has {} finite entries, expected {n}", v.len()),
                })
            }
            None => vec![c64::new(0.0, 0.0); n],
        };
        let norm_p = Self::normalize(problem)?;
        if norm_p.rho == 0.0 {
            return Ok(ControlSolution {
                loss_factor: 0.0,
                voltages: start,
                status: SolveStatus::Solved,
                diagnostics: Diagnostics {
                    note: Some("A = 0: every voltage gives eta = 0".into()),
                    ..Diagnostics::default()
                },
            });
        }
        let obj = &norm_p.objective;
        let scale = &norm_p.scale;
        let u0: Vec<c64> = start.iter().zip(scale).map(|(v, s)| v / s).collect();
        let mut x = LossFactorObjective::params(&u0);
        let st = &self.settings;
        let mut tried: Vec<String> = Vec::new();
        let (mut iterations, mut newton_steps, mut restarts) = (0usize, 0usize, 0usize);
        let mut radius = st.initial_radius;
        let mut retried = false;
        let far = 1e4 * (1.0 + norm(&x));
        loop {
            let at = match self.attempt(obj, x.clone(), radius) {
                Ok(at) => at,
                Err(e) => {
                    tried.push(format!("trust region (radius {radius:e}) errored: {e}"));
                    return Err(SolveError::NoConvergence {
                        solver: NAME.into(),
                        iterations,
                        residual: obj
                            .gradient(&x)
                            .map(|g| residual(&x, &g))
                            .unwrap_or(f64::MAX),
                        tried: tried.join("; "),
                    });
                }
            };
            iterations += at.iterations;
            newton_steps += at.newton_steps;
            tried.push(format!(
                "trust-region Newton/Steihaug from |u| = {:.3e} with radius {radius:e}: {} after {} iterations, gradient {:.3e}",
                norm(&x),
                at.reason,
                at.iterations,
                at.grad_norm
            ));
            x = at.x;
            let gn = at.grad_norm;
            // Iterates running off to |u| -> infinity: the supremum lies on z_n = 0
            // (estimated by the loss factor reached).
            let limit = if gn <= st.reduced_tolerance { 1e8 } else { far };
            if norm(&x) > limit {
                let z_n = 1.0 / (1.0 + norm(&x).powi(2)).sqrt();
                let sup = norm_p.rho * obj.rayleigh(&x) / (2.0 * PI);
                if sup.is_finite() {
                    return Err(SolveError::AtInfinity {
                        sup_loss_factor: sup,
                        z_n,
                    });
                }
            }
            if gn <= st.reduced_tolerance && gn.is_finite() {
                let (lo, big, v) = Self::curvature(obj, &x).ok_or_else(|| SolveError::Failed {
                    solver: NAME.into(),
                    status: "eigenvalues of the final Hessian failed".into(),
                })?;
                if lo < -1e-8 * big.max(f64::MIN_POSITIVE) {
                    if restarts < st.max_restarts {
                        restarts += 1;
                        tried.push(format!(
                            "second-order check: saddle (curvature {lo:.3e}), escaping along it"
                        ));
                        x = Self::escape(obj, &x, &v);
                        continue;
                    }
                    return Err(SolveError::NoConvergence {
                        solver: NAME.into(),
                        iterations,
                        residual: gn,
                        tried: tried.join("; "),
                    });
                }
                let u = obj.voltages(&x);
                let voltages: Vec<c64> = u.iter().zip(scale).map(|(u, s)| u * s).collect();
                let loss_factor = problem.loss_factor(&voltages);
                if !loss_factor.is_finite()
                    || voltages
                        .iter()
                        .any(|v| !v.re.is_finite() || !v.im.is_finite())
                {
                    return Err(SolveError::Failed {
                        solver: NAME.into(),
                        status: "non-finite loss factor at the converged voltages".into(),
                    });
                }
                let status = if gn <= st.tolerance {
                    SolveStatus::Solved
                } else {
                    SolveStatus::AlmostSolved
                };
                return Ok(ControlSolution {
                    voltages,
                    loss_factor,
                    status,
                    diagnostics: Diagnostics {
                        iterations,
                        residual: gn,
                        certificate_gap: None,
                        note: Some(format!(
                            "trust-region Newton (argmin TrustRegion + Steihaug, exact Hessian), \
                             {newton_steps} Newton endgame steps, {restarts} saddle escapes; \
                             second-order check: min curvature / max = {:.3e} (>= 0: global maximum)",
                            lo / big.max(f64::MIN_POSITIVE)
                        )),
                    },
                });
            }
            if !retried {
                retried = true;
                radius = (st.initial_radius * 0.1).min(st.max_radius);
                continue;
            }
            return Err(SolveError::NoConvergence {
                solver: NAME.into(),
                iterations,
                residual: if gn.is_finite() { gn } else { f64::MAX },
                tried: tried.join("; "),
            });
        }
    }
}
