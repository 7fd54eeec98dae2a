//! argmin's trust-region Newton (Steihaug subproblem) wrapped with a
//! gradient-norm stopping rule and a Newton step where the model is convex.
//!
//! Where the Hessian of `f = -r` is positive definite, the trust region's step is
//! the Newton step whenever that fits inside the radius; what differs is the
//! acceptance test. argmin's `TrustRegion` accepts a step by the ratio of actual to
//! predicted decrease of the cost, and once the predicted decrease falls below the
//! rounding of the cost (about `1e-16` on the normalized problem, i.e. a gradient
//! near `1e-8`) that ratio is noise and good Newton steps get rejected. So at
//! every iteration this solver first tries the plain Newton step (Cholesky of the
//! Hessian) if it is no longer than the attempt's initial trust radius (a step the
//! trust region would itself propose there), and takes it when it decreases the
//! gradient-norm residual without increasing the cost beyond its rounding;
//! otherwise (Hessian indefinite, a longer step, or no improvement in both) argmin's
//! trust region steps. This keeps the quadratic convergence to the root of Eq. 22
//! down to rounding and spares the trust region's bookkeeping (an inner executor
//! per step) where plain Newton already works; the trust region does the
//! globalization where `r` is not concave or the Newton step is long. A plain step
//! evaluates the cost, gradient and Hessian at its new point in one pass, into the
//! buffers of the state's previous iterate.

use crate::dense::newton_step_into;
use crate::objective::{zeros, FlatHessian, ObjectiveRef};
use argmin::core::{
    Error, IterState, Problem, Solver, State, TerminationReason, TerminationStatus, KV,
};
use argmin::solver::trustregion::{Steihaug, TrustRegion};

pub(crate) type St = IterState<Vec<f64>, Vec<f64>, (), FlatHessian, (), f64>;

pub(crate) fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// The stopping measure: `||grad|| (1 + ||x||^2)`; on the whitened problem this is
/// `2 ||[(C~ - r~) z']_{..n}||` (see [`Newton`](crate::Newton), "Stopping rule").
pub(crate) fn residual(x: &[f64], g: &[f64]) -> f64 {
    norm(g) * (1.0 + norm(x).powi(2))
}

#[derive(Clone)]
pub(crate) struct GuardedTrustRegion {
    tr: TrustRegion<Steihaug<Vec<f64>, f64>, f64>,
    tolerance: f64,
    /// Longest Newton step tried outside the trust region (its initial radius).
    max_newton_step: f64,
    stalled: usize,
    max_stalled: usize,
    /// The trust region's record of the cost predates a plain Newton step; it is
    /// re-seeded before the trust region steps again (not after every Newton step).
    reseed: bool,
    pub(crate) newton_steps: usize,
}

impl GuardedTrustRegion {
    pub(crate) fn new(
        n_unknowns: usize,
        tolerance: f64,
        radius: f64,
        max_radius: f64,
    ) -> Result<Self, Error> {
        // CG on a 2n x 2n system needs at most 2n steps in exact arithmetic; allow
        // a few more for rounding. The inner tolerance stays below the outer one
        // (Steihaug also stops when the gradient itself is below it).
        let sub = Steihaug::new()
            .with_epsilon((tolerance * 1e-3).min(1e-10))?
            .with_max_iters(2 * n_unknowns as u64 + 4);
        let tr = TrustRegion::new(sub)
            .with_max_radius(max_radius)?
            .with_radius(radius)?;
        Ok(Self {
            tr,
            tolerance,
            max_newton_step: radius,
            stalled: 0,
            max_stalled: 40,
            reseed: false,
            newton_steps: 0,
        })
    }
}

/// The objective inside argmin's `Problem`. The plain Newton steps evaluate it
/// directly: `Problem`'s per-call evaluation counter (a `HashMap` keyed by name,
/// which this crate never reads) costs as much as the evaluation itself here, so
/// argmin's function counts cover the trust region's evaluations only.
fn objective<'a>(problem: &Problem<ObjectiveRef<'a>>) -> Result<ObjectiveRef<'a>, Error> {
    problem
        .problem
        .as_ref()
        .copied()
        .ok_or_else(|| Error::msg("no problem"))
}

fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl<'a> Solver<ObjectiveRef<'a>, St> for GuardedTrustRegion {
    fn name(&self) -> &str {
        "trust-region Newton (Steihaug) with plain Newton steps"
    }

    /// Cost, gradient and Hessian at the start in one evaluation, then argmin's
    /// `TrustRegion::init` (which keeps what the state already holds).
    fn init(
        &mut self,
        problem: &mut Problem<ObjectiveRef<'a>>,
        state: St,
    ) -> Result<(St, Option<KV>), Error> {
        let state = match state.get_param() {
            Some(x) if state.get_gradient().is_none() && state.get_hessian().is_none() => {
                let k = x.len();
                let (mut g, mut h) = (zeros(k), zeros(k * k));
                let cost = objective(problem)?
                    .0
                    .cost_gradient_hessian(x, &mut g, &mut h);
                // Non-finite derivatives: left to `TrustRegion::init`, which reports them.
                if cost.is_finite() && all_finite(&g) && all_finite(&h) {
                    state
                        .cost(cost)
                        .gradient(g)
                        .hessian(FlatHessian { dim: k, data: h })
                } else {
                    state
                }
            }
            _ => state,
        };
        self.tr.init(problem, state)
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<ObjectiveRef<'a>>,
        mut state: St,
    ) -> Result<(St, Option<KV>), Error> {
        // The plain Newton step, into the storage of the previous iterate (argmin
        // keeps it as history only; reusing it spares an allocation per step).
        let k = state.get_param().map_or(0, Vec::len);
        let mut xn = state
            .take_prev_param()
            .unwrap_or_else(|| Vec::with_capacity(k));
        let gn = {
            let x = state
                .get_param()
                .ok_or_else(|| Error::msg("no parameter"))?;
            let g = state
                .get_gradient()
                .ok_or_else(|| Error::msg("no gradient"))?;
            xn.clear();
            xn.resize(x.len(), 0.0);
            let stepped = state
                .get_hessian()
                .is_some_and(|h| newton_step_into(h, g, &mut xn))
                && norm(&xn) <= self.max_newton_step;
            if stepped {
                for (a, b) in xn.iter_mut().zip(x) {
                    *a += b;
                }
                Some(residual(x, g))
            } else {
                None
            }
        };
        if let Some(gn) = gn {
            let mut gnew = state
                .take_prev_gradient()
                .unwrap_or_else(|| Vec::with_capacity(k));
            gnew.resize(k, 0.0);
            let mut hnew = state.take_prev_hessian().unwrap_or_else(|| FlatHessian {
                dim: k,
                data: Vec::with_capacity(k * k),
            });
            hnew.data.resize(k * k, 0.0);
            let cost = objective(problem)?
                .0
                .cost_gradient_hessian(&xn, &mut gnew, &mut hnew.data);
            if all_finite(&gnew) && residual(&xn, &gnew) < gn {
                let f = state.get_cost();
                // Downhill in f (uphill in the loss factor), up to rounding.
                if cost <= f + 8.0 * f64::EPSILON * f.abs() {
                    if !all_finite(&hnew.data) {
                        return Err(Error::msg("non-finite Hessian (z^H B z <= 0?)"));
                    }
                    let state = state.param(xn).cost(cost).gradient(gnew).hessian(hnew);
                    self.reseed = true;
                    self.stalled = 0;
                    self.newton_steps += 1;
                    return Ok((state, None));
                }
            }
        }
        let x = state
            .get_param()
            .cloned()
            .ok_or_else(|| Error::msg("no parameter"))?;
        let state = if self.reseed {
            self.reseed = false;
            self.tr.init(problem, state)?.0
        } else {
            state
        };
        let (state, kv) = self.tr.next_iter(problem, state)?;
        if state.get_param() == Some(&x) {
            self.stalled += 1;
        } else {
            self.stalled = 0;
        }
        Ok((state, kv))
    }

    fn terminate(&mut self, state: &St) -> TerminationStatus {
        match (state.get_param(), state.get_gradient()) {
            (Some(x), Some(g)) if residual(x, g) <= self.tolerance => {
                TerminationStatus::Terminated(TerminationReason::SolverConverged)
            }
            _ if self.stalled >= self.max_stalled => TerminationStatus::Terminated(
                TerminationReason::SolverExit("trust region stalled".into()),
            ),
            _ => TerminationStatus::NotTerminated,
        }
    }
}
