//! clarabel's termination status in acld's terms, one mapping for every clarabel
//! integration (the `clarabel` backend and the response-minimizing QP).
//!
//! `Solved` and `AlmostSolved` pass (the latter reported as such). Everything else
//! is [`SolveError::Failed`], `MaxIterations` and `InsufficientProgress` included:
//! clarabel stopped before meeting its tolerances, so its iterate carries no
//! optimality certificate, and reporting it as a maximum or a minimum would state
//! something that was not found. (The QP's projection and monotone polish keep a
//! feasible point and can only lower the objective, but they do not certify the
//! minimum either.)

use acld_core::control::{SolveError, SolveStatus};
use clarabel::solver::SolverStatus;

/// Maps clarabel's `status` for the backend called `solver`.
pub(crate) fn from_clarabel(status: SolverStatus, solver: &str) -> Result<SolveStatus, SolveError> {
    let failed = |s: &str| {
        Err(SolveError::Failed {
            solver: solver.into(),
            status: s.into(),
        })
    };
    match status {
        SolverStatus::Solved => Ok(SolveStatus::Solved),
        SolverStatus::AlmostSolved => Ok(SolveStatus::AlmostSolved),
        SolverStatus::PrimalInfeasible => failed("primal infeasible"),
        SolverStatus::DualInfeasible => failed("dual infeasible"),
        SolverStatus::AlmostPrimalInfeasible => failed("almost primal infeasible"),
        SolverStatus::AlmostDualInfeasible => failed("almost dual infeasible"),
        SolverStatus::MaxIterations => failed("iteration limit reached"),
        SolverStatus::MaxTime => failed("time limit reached"),
        SolverStatus::NumericalError => failed("numerical error"),
        SolverStatus::InsufficientProgress => failed("insufficient progress"),
        SolverStatus::CallbackTerminated => failed("terminated by callback"),
        SolverStatus::Unsolved => failed("not solved"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_solved_and_almost_solved_pass() {
        let all = [
            SolverStatus::Unsolved,
            SolverStatus::Solved,
            SolverStatus::PrimalInfeasible,
            SolverStatus::DualInfeasible,
            SolverStatus::AlmostSolved,
            SolverStatus::AlmostPrimalInfeasible,
            SolverStatus::AlmostDualInfeasible,
            SolverStatus::MaxIterations,
            SolverStatus::MaxTime,
            SolverStatus::NumericalError,
            SolverStatus::InsufficientProgress,
            SolverStatus::CallbackTerminated,
        ];
        for s in all {
            let r = from_clarabel(s, "x");
            match s {
                SolverStatus::Solved => assert_eq!(r, Ok(SolveStatus::Solved)),
                SolverStatus::AlmostSolved => assert_eq!(r, Ok(SolveStatus::AlmostSolved)),
                _ => assert!(
                    matches!(&r, Err(SolveError::Failed { solver, .. }) if solver == "x"),
                    "{s:?} gave {r:?}"
                ),
            }
        }
    }
}
