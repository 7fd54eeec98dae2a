//! Globalized Newton on the coupled multi-patch stationarity system (Eq. 22).
//!
//! The loss factor `eta(V) = z^H A z / (2 pi z^H B z)`, `z = [V_1 .. V_n, 1]`
//! (Eq. 20), is maximized over `2n` real unknowns. Its stationarity condition
//! `d eta / d V* = 0` is Eq. 22 (for `n` patches a coupled system of complex
//! cubics in `V` and `V*`; for one patch it reduces to the quadratic Eq. 23).
//! [`Newton`] minimizes `f = -eta` with argmin's trust-region method and the
//! Steihaug-CG subproblem, using the exact Hessian from Wirtinger calculus
//! ([`LossFactorObjective`]), on the pencil whitened by the Cholesky factor of `B`
//! (an affine change of the voltages, see [`Newton`]). Where the Hessian of `f` is
//! positive definite and the Newton step short, that step is taken directly when it
//! improves both the cost and the residual; elsewhere the trust region handles the
//! indefinite Hessian, so the iteration climbs to the maximum instead of stopping
//! at a saddle, and a final second-order check certifies it.
//!
//! ```no_run
//! use acld_core::control::{SolveOptions, SolverWorkspace, VoltageSolver};
//! use acld_iterative::{Newton, NewtonSettings};
//! # fn demo(problem: &acld_core::control::ControlProblem) -> Result<(), Box<dyn std::error::Error>> {
//! let solver = Newton::new(NewtonSettings::builder().tolerance(1e-12).build()?);
//! let mut ws = SolverWorkspace::new();
//! let sol = solver.solve(problem, &SolveOptions::unlimited(), &mut ws)?;
//! println!("eta = {} after {} iterations", sol.loss_factor, sol.diagnostics.iterations);
//! # Ok(()) }
//! ```

#![warn(missing_docs)]

mod dense;
mod dim;
mod guarded;
mod normalize;
mod objective;
mod settings;

pub use objective::{LossFactorObjective, Wirtinger};
pub use settings::{NewtonSettings, NewtonSettingsBuilder, SettingsError};

use acld_core::control::{
    Capabilities, ControlProblem, ControlSolution, Diagnostics, SolveError, SolveOptions,
    SolveStatus, SolverWorkspace, VoltageSolver,
};
use argmin::core::{CostFunction, Executor, State, TerminationReason};
use guarded::{norm, residual, GuardedTrustRegion};
use num_complex::Complex64 as c64;
use objective::{FlatHessian, ObjectiveRef};
use std::f64::consts::PI;
use std::fmt::Write as _;

/// Name under which [`Newton`] registers (`--solver newton`).
pub const NAME: &str = "newton";

/// Trust-region Newton (argmin `TrustRegion` + `Steihaug`, exact Hessian) on the
/// Eq. 22 stationarity system; any patch count, no voltage limits.
///
/// # Iteration
/// One argmin `Executor` runs a solver that, at each iteration, first tries the
/// plain Newton step (Cholesky of the Hessian of `f = -r~`): if the Hessian is
/// positive definite, the step no longer than the initial trust radius, and it
/// lowers the residual without raising `f` beyond rounding, it is taken; otherwise
/// argmin's `TrustRegion` with the `Steihaug` subproblem steps. Near a strict
/// maximum both propose the same step; the plain one is accepted by a test that
/// stays meaningful below the rounding of the cost, where the trust region's ratio
/// of actual to predicted decrease is noise.
///
/// # Scaling
/// argmin works on a normalized problem. With `D = diag(B_ii)^{-1/2}` (unit
/// diagonal) and the Cholesky factorization `D B D = L L^H`, the forms become
/// `C = L^{-1} D A D L^{-H}` and the identity, and the unknowns are the chart
/// coordinates `y` of `z' = L^H D^{-1} z = c [y, 1]` (`c > 0`), so that
/// `eta = rho r~(y) / (2 pi)` with `r~(y) = z'^H C~ z' / z'^H z'`,
/// `C~ = C / rho`, `rho = ||C||_F` (hence `r~ <= 1`). `y` is an affine, invertible
/// function of `V`; `y = 0` is the voltage that minimizes the reference energy
/// `z^H B z` (the host's bending) and the passive `V = 0` sits at
/// `||y||^2 = 1 / s - 1`, `s = L_nn^2` the last pivot of `D B D`. The normalized problem is
/// unchanged by scaling `A` or `B` by constants and by any invertible linear change
/// of the voltage coordinates, so tolerances are scale-free; and since `B` becomes
/// the identity, rounding in `z^H B z` no longer grows with the condition of `B`
/// (near a resonance `D B D` has condition `10^3` for one patch and `10^9` for
/// eight, which kept the former diagonal scaling from reaching its tolerance).
///
/// # Start
/// `options.start` when given. Otherwise the better (larger loss factor) of the
/// passive `V = 0` and the bending-null voltage `y = 0` (`V_B = -B_vv^{-1} b`,
/// `b` the last column of `B` above the diagonal): both come from `B` alone, and
/// the maximizer sits where the bending energy is small.
///
/// # Stopping rule
/// The residual is `||grad_y r~|| (1 + ||y||^2)`: the Euclidean norm of the real
/// gradient of the normalized Rayleigh quotient in the normalized unknowns, times
/// `1 + ||y||^2`. On the whitened problem it equals `2 ||[(C~ - r~ I) z']_{..n}||`
/// at `z' = [y, 1]` and bounds twice the eigen-residual `||(C~ - r~ I) z^||` of the
/// unit vector `z^ = z' / ||z'||` (a backward error relative to `||C~||_F = 1`); it
/// bounds the gradient norm in the Fubini-Study metric of the projective space of
/// `z'`, which keeps iterates drifting towards a maximizer at infinity (`z_n = 0`,
/// where the affine gradient decays like `||y||^-3`) from passing as converged.
/// `Solved` when it is at most [`NewtonSettings::tolerance`] (default `1e-12`),
/// `AlmostSolved` when at most [`NewtonSettings::reduced_tolerance`] (default
/// `1e-8`); it is reported in [`Diagnostics::residual`]. Iterates with
/// `||y|| > 1e4 (1 + ||y_0||)` at the end of an unconverged run, or `> 1e8` at a
/// converged one, give [`SolveError::AtInfinity`].
///
/// # Second-order check
/// Every critical point of a generalized Rayleigh quotient other than the top
/// eigenvector is a saddle or a minimum, so a critical point at which the Hessian of
/// `-r~` is positive semi-definite (smallest eigenvalue `>= -1e-8` times the largest
/// magnitude) is the global maximum. A saddle is escaped along its direction of
/// ascent (at most [`NewtonSettings::max_restarts`] times).
#[derive(Clone, Debug, Default)]
pub struct Newton {
    settings: NewtonSettings,
}

/// One run of the argmin executor.
struct Attempt {
    x: Vec<f64>,
    /// The Hessian of `f = -r~` at `x`.
    hessian: Option<FlatHessian>,
    grad_norm: f64,
    iterations: usize,
    newton_steps: usize,
    reason: Option<TerminationReason>,
}

/// What one step of the solve did; written out only if the solve fails.
enum Tried {
    Run {
        from: f64,
        radius: f64,
        reason: Option<TerminationReason>,
        iterations: usize,
        grad_norm: f64,
    },
    Errored {
        radius: f64,
        message: String,
    },
    Saddle {
        curvature: f64,
    },
}

impl std::fmt::Display for Tried {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Tried::Run {
                from,
                radius,
                reason,
                iterations,
                grad_norm,
            } => write!(
                f,
                "trust-region Newton/Steihaug from |y| = {from:.3e} with radius {radius:e}: {} after {iterations} iterations, gradient {grad_norm:.3e}",
                reason.as_ref().map_or("not terminated", |r| r.text())
            ),
            Tried::Errored { radius, message } => {
                write!(f, "trust region (radius {radius:e}) errored: {message}")
            }
            Tried::Saddle { curvature } => write!(
                f,
                "second-order check: saddle (curvature {curvature:.3e}), escaping along it"
            ),
        }
    }
}

/// Room for the success note without regrowing it.
const NOTE_CAPACITY: usize = 192;

/// `eta = z^H A z / (2 pi z^H B z)` of the original pencil at `V` (Eq. 20).
fn loss_factor(problem: &ControlProblem, voltages: &[c64]) -> f64 {
    acld_core::pencil::loss_factor_at(&problem.dissipation, &problem.reference, voltages)
}

fn joined(tried: &[Tried]) -> String {
    tried
        .iter()
        .map(Tried::to_string)
        .collect::<Vec<_>>()
        .join("; ")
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

    fn attempt(
        &self,
        objective: &LossFactorObjective,
        x0: Vec<f64>,
        radius: f64,
    ) -> Result<Attempt, String> {
        let st = &self.settings;
        let solver = GuardedTrustRegion::new(x0.len(), st.tolerance, radius, st.max_radius)
            .map_err(|e| e.to_string())?;
        // A borrowed view: the executor takes its problem by value.
        let mut res = Executor::new(ObjectiveRef(objective), solver)
            .configure(|s| s.param(x0).max_iters(st.max_iter as u64))
            .ctrlc(false)
            .timer(false)
            .run()
            .map_err(|e| e.to_string())?;
        let state = &mut res.state;
        let x = state.take_param().ok_or("no final parameter")?;
        let grad_norm = state
            .get_gradient()
            .map(|g| residual(&x, g))
            .unwrap_or(f64::INFINITY);
        Ok(Attempt {
            hessian: state.take_hessian(),
            x,
            grad_norm,
            iterations: state.get_iter() as usize,
            newton_steps: res.solver.newton_steps,
            reason: state.get_termination_reason().cloned(),
        })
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

    /// Maximizes `eta` (Eq. 20) by solving Eq. 22 from `options.start` (else the
    /// better of the passive `V = 0` and the bending-null voltage); see [`Newton`]
    /// for scaling, start, stopping and certification.
    fn solve_supported(
        &self,
        problem: &ControlProblem,
        options: &SolveOptions,
        _ws: &mut SolverWorkspace,
    ) -> Result<ControlSolution, SolveError> {
        let n = problem.n_patches();
        // The start was validated with the options (one finite entry per patch).
        let start: Vec<c64> = match &options.start {
            Some(v) => v.clone(),
            None => vec![c64::new(0.0, 0.0); n],
        };
        let norm_p = normalize::whiten(problem)?;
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
        let mut x = norm_p.chart_params_of(&start);
        if options.start.is_none() {
            // The bending-null voltage (y = 0, where z^H B z is least) when it beats
            // the passive start: the maximizer sits where the bending energy is small.
            if obj.rayleigh_at_centre() > obj.rayleigh(&x) {
                x.fill(0.0);
            }
        }
        let st = &self.settings;
        let mut tried: Vec<Tried> = Vec::new();
        let (mut iterations, mut newton_steps, mut restarts) = (0usize, 0usize, 0usize);
        let mut radius = st.initial_radius;
        let mut retried = false;
        let far = 1e4 * (1.0 + norm(&x));
        loop {
            let at = match self.attempt(obj, x.clone(), radius) {
                Ok(at) => at,
                Err(message) => {
                    tried.push(Tried::Errored { radius, message });
                    let res = residual(&x, &obj.rayleigh_gradient(&x));
                    return Err(SolveError::NoConvergence {
                        solver: NAME.into(),
                        iterations,
                        residual: if res.is_finite() { res } else { f64::MAX },
                        tried: joined(&tried),
                    });
                }
            };
            iterations += at.iterations;
            newton_steps += at.newton_steps;
            // Recorded (for a failure's message) once the attempt is known not to
            // have ended the solve.
            let run = Tried::Run {
                from: norm(&x),
                radius,
                reason: at.reason,
                iterations: at.iterations,
                grad_norm: at.grad_norm,
            };
            x = at.x;
            let gn = at.grad_norm;
            // Iterates running off to |y| -> infinity: the supremum lies on z_n = 0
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
                let (lo, big, v) = at
                    .hessian
                    .as_ref()
                    .and_then(dense::extreme_eigen)
                    .ok_or_else(|| SolveError::Failed {
                        solver: NAME.into(),
                        status: "eigenvalues of the final Hessian failed".into(),
                    })?;
                if lo < -1e-8 * big.max(f64::MIN_POSITIVE) {
                    tried.push(run);
                    if restarts < st.max_restarts {
                        restarts += 1;
                        tried.push(Tried::Saddle { curvature: lo });
                        x = Self::escape(obj, &x, &v);
                        continue;
                    }
                    return Err(SolveError::NoConvergence {
                        solver: NAME.into(),
                        iterations,
                        residual: gn,
                        tried: joined(&tried),
                    });
                }
                let voltages = norm_p.voltages_of_params(&x);
                let loss_factor = loss_factor(problem, &voltages);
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
                let mut note = String::with_capacity(NOTE_CAPACITY);
                // Writing into a String cannot fail.
                let _ = write!(
                    note,
                    "trust-region Newton (argmin TrustRegion + Steihaug, exact Hessian), \
                     {newton_steps} plain Newton steps, {restarts} saddle escapes; \
                     second-order check: min curvature / max = {:.3e} (>= 0: global maximum)",
                    lo / big.max(f64::MIN_POSITIVE)
                );
                return Ok(ControlSolution {
                    voltages,
                    loss_factor,
                    status,
                    diagnostics: Diagnostics {
                        iterations,
                        residual: gn,
                        certificate_gap: None,
                        note: Some(note),
                    },
                });
            }
            tried.push(run);
            if !retried {
                retried = true;
                radius = (st.initial_radius * 0.1).min(st.max_radius);
                continue;
            }
            return Err(SolveError::NoConvergence {
                solver: NAME.into(),
                iterations,
                residual: if gn.is_finite() { gn } else { f64::MAX },
                tried: joined(&tried),
            });
        }
    }
}
