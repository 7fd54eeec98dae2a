//! argmin's trust-region Newton (Steihaug subproblem) wrapped with a
//! gradient-norm stopping rule and a local Newton endgame.
//!
//! argmin's `TrustRegion` accepts a step by the ratio of actual to predicted
//! decrease of the cost. Once the predicted decrease falls below the rounding of
//! the cost (about `1e-16` on the normalized problem, i.e. a gradient near `1e-8`),
//! that ratio is noise and good Newton steps get rejected. Near a strict local
//! maximum (Hessian of `f = -r` positive definite, gradient small) this solver
//! therefore takes the plain Newton step and accepts it when it decreases the
//! gradient norm, which restores the quadratic convergence to the root of Eq. 22.

use crate::objective::LossFactorObjective;
use argmin::core::{
    Error, IterState, Problem, Solver, State, TerminationReason, TerminationStatus, KV,
};
use argmin::solver::trustregion::{Steihaug, TrustRegion};
use faer::{prelude::Solve, Mat, Side};

pub(crate) type St = IterState<Vec<f64>, Vec<f64>, (), Vec<Vec<f64>>, (), f64>;

pub(crate) fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// The stopping measure: `||grad|| (1 + ||x||^2)`, an upper bound of the gradient
/// norm in the Fubini-Study metric of the projective space of `z = [u, 1]`. In the
/// affine chart the gradient of a Rayleigh quotient decays like `||x||^-3` towards a
/// direction at infinity; the factor keeps such points from passing as converged.
pub(crate) fn residual(x: &[f64], g: &[f64]) -> f64 {
    norm(g) * (1.0 + norm(x).powi(2))
}

/// The Newton step `-H^{-1} g` if `H` is positive definite (Cholesky), else `None`.
pub(crate) fn newton_step(h: &[Vec<f64>], g: &[f64]) -> Option<Vec<f64>> {
    let m = g.len();
    let hm = Mat::<f64>::from_fn(m, m, |i, j| 0.5 * (h[i][j] + h[j][i]));
    let llt = hm.llt(Side::Lower).ok()?;
    let rhs = Mat::<f64>::from_fn(m, 1, |i, _| -g[i]);
    let p = llt.solve(&rhs);
    let p: Vec<f64> = (0..m).map(|i| p[(i, 0)]).collect();
    p.iter().all(|v| v.is_finite()).then_some(p)
}

#[derive(Clone)]
pub(crate) struct GuardedTrustRegion {
    tr: TrustRegion<Steihaug<Vec<f64>, f64>, f64>,
    tolerance: f64,
    polish_below: f64,
    stalled: usize,
    max_stalled: usize,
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
            polish_below: 1e-4,
            stalled: 0,
            max_stalled: 40,
            newton_steps: 0,
        })
    }
}

impl Solver<LossFactorObjective, St> for GuardedTrustRegion {
    fn name(&self) -> &str {
        "trust-region Newton (Steihaug) with Newton endgame"
    }

    fn init(
        &mut self,
        problem: &mut Problem<LossFactorObjective>,
        state: St,
    ) -> Result<(St, Option<KV>), Error> {
        self.tr.init(problem, state)
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<LossFactorObjective>,
        state: St,
    ) -> Result<(St, Option<KV>), Error> {
        let x = state
            .get_param()
            .cloned()
            .ok_or_else(|| Error::msg("no parameter"))?;
        let g = state
            .get_gradient()
            .cloned()
            .ok_or_else(|| Error::msg("no gradient"))?;
        let gn = residual(&x, &g);
        if gn < self.polish_below {
            if let Some(p) = state.get_hessian().and_then(|h| newton_step(h, &g)) {
                let xn: Vec<f64> = x.iter().zip(&p).map(|(a, b)| a + b).collect();
                if let Ok(gnew) = problem.gradient(&xn) {
                    if residual(&xn, &gnew) < gn {
                        let cost = problem.cost(&xn)?;
                        let hess = problem.hessian(&xn)?;
                        let state = state.param(xn).cost(cost).gradient(gnew).hessian(hess);
                        // Re-seed the trust region's own record of the cost.
                        let (state, _) = self.tr.init(problem, state)?;
                        self.stalled = 0;
                        self.newton_steps += 1;
                        return Ok((state, None));
                    }
                }
            }
        }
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
