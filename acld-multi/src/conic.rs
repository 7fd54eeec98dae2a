//! The `clarabel` backend: the same limited maximization as a conic program.
//!
//! * One patch (every build): the dual `min t : t B - A + mu D >= 0, mu >= 0`
//!   with `D = diag(1, -1)` (scaled variables, `|w| <= 1`). The 2x2 Hermitian
//!   `M = [[p, q], [q*, r]]` is PSD iff `p, r >= 0` and `p r >= |q|^2`, i.e.
//!   `(p + r, p - r, 2 Re q, 2 Im q)` lies in the second-order cone of dimension 4.
//!   `V` is recovered from the null vector of the optimal `M` (either row) and
//!   from the cone's dual variable, which is the Shor matrix
//!   `Z = [[y0 + y1, y2 + i y3], [y2 - i y3, y0 - y1]]` (`w = Z_01 / Z_11`); the
//!   candidate with the larger loss factor after clipping to the limit is kept.
//!   The program has a fixed shape (with and without the limit), so the caller's
//!   [`SolverWorkspace`] keeps one clarabel solver per shape and settings and only
//!   updates its data;
//!   no presolve, equilibration (the data are already scaled) or iterative
//!   refinement, which makes a kept solver's answer identical to a fresh one's.
//! * Any patch count (cargo feature `sdp`): the Shor relaxation (after
//!   Charnes-Cooper) `max tr(A Z) : tr(B Z) = 1, Z_kk <= Z_nn, Z >= 0` with the
//!   Hermitian `Z = X + i Y` imposed PSD through its real embedding
//!   `[[X, -Y], [Y, X]]` in clarabel's PSD triangle cone; `V` comes from the top
//!   eigenvector of `Z`, and the multipliers `mu` from the duals of the limit rows.
//!
//! Either way the reported certificate gap is `g(mu) / (2 pi) - eta(V)` with
//! `g(mu) = lambda_max(A - sum mu_k D_k, B)` evaluated here in Rust at
//! clarabel's multipliers, a valid upper bound for any `mu >= 0` (weak duality);
//! for one patch in the closed form of module `one`.

use crate::dual::DualFn;
use crate::linalg::form;
use crate::one::{self, M2};
use crate::prep::Prepared;
use acld_core::control::{
    Capabilities, ControlProblem, ControlSolution, Diagnostics, SolveError, SolveOptions,
    SolveStatus, SolverWorkspace, VoltageSolver,
};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use faer::Mat;
use num_complex::Complex64 as c64;
use std::f64::consts::PI;

/// The conic backend (`"clarabel"`). In the default build it handles one patch
/// (second-order cone); with the cargo feature `sdp` any patch count (PSD cone).
/// Patches without a limit (`max_voltage` absent or `+inf`) are left free.
#[derive(Clone, Debug, PartialEq)]
pub struct Clarabel {
    /// Clarabel's `tol_gap_abs`, `tol_gap_rel` and `tol_feas` (default `1e-10`).
    pub tolerance: f64,
    /// Clarabel's `max_iter` (default 200).
    pub max_iterations: u32,
    /// Print clarabel's iteration log (default `false`).
    pub verbose: bool,
}

impl Default for Clarabel {
    fn default() -> Self {
        Self {
            tolerance: 1e-10,
            max_iterations: 200,
            verbose: false,
        }
    }
}

const NAME: &str = "clarabel";

fn failed(status: impl Into<String>) -> SolveError {
    SolveError::Failed {
        solver: NAME.into(),
        status: status.into(),
    }
}

impl Clarabel {
    /// Whether this build has the PSD cone (cargo feature `sdp`).
    pub const fn has_sdp() -> bool {
        cfg!(feature = "sdp")
    }

    fn settings(&self) -> Result<DefaultSettings<f64>, SolveError> {
        DefaultSettingsBuilder::default()
            .verbose(self.verbose)
            .max_iter(self.max_iterations)
            .tol_gap_abs(self.tolerance)
            .tol_gap_rel(self.tolerance)
            .tol_feas(self.tolerance)
            .build()
            .map_err(|e| failed(format!("invalid clarabel settings: {e}")))
    }
}

/// Maps clarabel's status to ours (the mapping shared with the minimizing QP).
fn map_status(status: SolverStatus) -> Result<SolveStatus, SolveError> {
    crate::status::from_clarabel(status, NAME)
}

/// A CSC matrix from dense rows.
#[cfg(feature = "sdp")]
fn csc(rows: &[Vec<f64>], ncols: usize) -> CscMatrix<f64> {
    let mut colptr = vec![0usize];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for j in 0..ncols {
        for (i, row) in rows.iter().enumerate() {
            if row[j] != 0.0 {
                rowval.push(i);
                nzval.push(row[j]);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(rows.len(), ncols, colptr, rowval, nzval)
}

impl VoltageSolver for Clarabel {
    fn name(&self) -> &'static str {
        NAME
    }

    fn capabilities(&self) -> Capabilities {
        Capabilities {
            max_patches: if Self::has_sdp() { None } else { Some(1) },
            voltage_limits: true,
        }
    }

    fn solve_supported(
        &self,
        problem: &ControlProblem,
        options: &SolveOptions,
        ws: &mut SolverWorkspace,
    ) -> Result<ControlSolution, SolveError> {
        let prep = Prepared::new(problem, options)?;
        let dual = DualTop::new(&prep)?; // B definite, else Unbounded
        let (w, mu, status, iterations, note) = match prep.m() {
            0 => (
                Vec::new(),
                Vec::new(),
                SolveStatus::Solved,
                0,
                "all patches held at V = 0".to_string(),
            ),
            1 => self.solve_soc(&prep, ws.state::<SocSolvers>())?,
            _ => self.solve_sdp(&prep)?,
        };
        let (w, bound, note) = if prep.m() == 0 {
            (w, None, note)
        } else {
            // A second candidate: the null vector of the dual matrix at
            // clarabel's multipliers, i.e. the top eigenvector of
            // (A - sum mu_k D_k, B), clipped. Kept if its loss factor is larger
            // (the conic Z is accurate only to the solver's tolerance, and eta is
            // flat at the optimum, so its V is less accurate than its eta).
            let (bound, x) = dual.top(&mu)?;
            let eta_of = |w: &[c64]| {
                let mut z = w.to_vec();
                z.push(c64::new(1.0, 0.0));
                form(&prep.a, &z) / form(&prep.b, &z)
            };
            let mut w = w;
            let mut note = note;
            if x[prep.m()].norm() > 0.0 {
                let w2 = prep.w_of_z(&x);
                if eta_of(&w2) > eta_of(&w) {
                    w = w2;
                    note.push_str("; V from the dual matrix's null vector");
                } else {
                    note.push_str("; V from the conic primal");
                }
            }
            (w, Some(bound / (2.0 * PI)), note)
        };
        let voltages = prep.voltages(&w);
        let loss_factor = problem.loss_factor(&voltages);
        if !loss_factor.is_finite() {
            return Err(failed("non-finite loss factor at the recovered voltages"));
        }
        Ok(ControlSolution {
            voltages,
            loss_factor,
            status,
            diagnostics: Diagnostics {
                iterations,
                residual: 0.0,
                certificate_gap: bound.map(|b| b - loss_factor),
                note: Some(note),
            },
        })
    }
}

type Conic = (Vec<c64>, Vec<f64>, SolveStatus, usize, String);

/// What a kept one-patch solver was built for: a new problem reuses it only
/// through data updates, with the same settings and sparsity pattern.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct SocKey {
    tolerance: u64,
    max_iterations: u32,
    limited: bool,
}

/// A kept one-patch solver with what it was built for.
type KeptSolver = Option<(SocKey, DefaultSolver<f64>)>;

/// The kept one-patch solvers in the caller's [`SolverWorkspace`], without and
/// with the limit: the setup (KKT assembly, symbolic factorization) is done once,
/// not per frequency.
#[derive(Default)]
struct SocSolvers([KeptSolver; 2]);

/// The dual function `g(mu) = lambda_max(A - sum mu_k D_k, B)` of the scaled
/// pencil with its top eigenvector: in closed form for one kept patch (2x2), the
/// general whitened form otherwise.
enum DualTop<'a> {
    One { a: M2, b: M2 },
    General(DualFn<'a>),
}

impl<'a> DualTop<'a> {
    /// [`SolveError::Unbounded`] when `B` is singular.
    fn new(prep: &'a Prepared) -> Result<Self, SolveError> {
        if prep.m() == 1 {
            let (a, b) = (one::m2(&prep.a), one::m2(&prep.b));
            one::geig2(&a, &b)?;
            Ok(Self::One { a, b })
        } else {
            Ok(Self::General(DualFn::new(prep, Mat::zeros(0, 0))?))
        }
    }

    /// `(g(mu), x)`, `x` the `B`-normalized top eigenvector (length `m + 1`).
    fn top(&self, mu: &[f64]) -> Result<(f64, Vec<c64>), SolveError> {
        match self {
            Self::One { a, b } => {
                let m = mu.first().copied().unwrap_or(0.0);
                let shifted = [[a[0][0] - m, a[0][1]], [a[1][0], a[1][1] + m]];
                let e = one::geig2(&shifted, b)?;
                Ok((e.lambda[0], e.x[0].to_vec()))
            }
            Self::General(df) => {
                let ev = df.eval(mu)?;
                Ok((ev.lam[0], df.top_x(&ev)))
            }
        }
    }
}

impl Clarabel {
    /// One patch: the dual as a 4-dimensional second-order cone (plus `mu >= 0`).
    fn solve_soc(&self, prep: &Prepared, kept: &mut SocSolvers) -> Result<Conic, SolveError> {
        let (a, b) = (&prep.a, &prep.b);
        let limited = prep.limited[0];
        // s = bv - Ax, x = (t, mu): s = (p + r, p - r, 2 Re q, 2 Im q [, mu]).
        // A's entries by columns in a fixed pattern (explicit zeros kept), so that
        // a kept solver takes a new problem through `update_A`.
        let mut nz = vec![
            -(b[(0, 0)].re + b[(1, 1)].re),
            -(b[(0, 0)].re - b[(1, 1)].re),
            -2.0 * b[(0, 1)].re,
            -2.0 * b[(0, 1)].im,
        ];
        let mut bv = vec![
            -(a[(0, 0)].re + a[(1, 1)].re),
            -(a[(0, 0)].re - a[(1, 1)].re),
            -2.0 * a[(0, 1)].re,
            -2.0 * a[(0, 1)].im,
        ];
        if limited {
            nz.extend([-2.0, -1.0]);
            bv.push(0.0);
        }
        let key = SocKey {
            tolerance: self.tolerance.to_bits(),
            max_iterations: self.max_iterations,
            limited,
        };
        let cached = if self.verbose {
            None
        } else {
            kept.0[limited as usize].take()
        };
        let mut solver = match cached {
            Some((k, mut solver)) if k == key => {
                solver
                    .update_A(&nz)
                    .and_then(|()| solver.update_b(&bv))
                    .map_err(|e| failed(format!("clarabel data update: {e}")))?;
                solver
            }
            _ => self.soc_solver(limited, nz, &bv)?,
        };
        solver.solve();
        let out = self.soc_solution(prep, &solver);
        // Kept for the next problem only after a clean solve.
        if out.is_ok() && !self.verbose {
            kept.0[limited as usize] = Some((key, solver));
        }
        out
    }

    /// A new clarabel solver of the one-patch cone program with the column-wise
    /// entries `nz` of its constraint matrix (module docs) and right-hand side `bv`.
    fn soc_solver(
        &self,
        limited: bool,
        nz: Vec<f64>,
        bv: &[f64],
    ) -> Result<DefaultSolver<f64>, SolveError> {
        let (nx, colptr, rowval) = if limited {
            (2, vec![0, 4, 6], vec![0, 1, 2, 3, 1, 4])
        } else {
            (1, vec![0, 4], vec![0, 1, 2, 3])
        };
        let amat = CscMatrix::new(bv.len(), nx, colptr, rowval, nz);
        let mut cones = vec![SupportedConeT::SecondOrderConeT(4)];
        if limited {
            cones.push(SupportedConeT::NonnegativeConeT(1));
        }
        let pmat = CscMatrix::zeros((nx, nx));
        let mut c = vec![0.0; nx];
        c[0] = 1.0;
        // The data are already scaled (tr B = 1, |w| <= 1): no equilibration, which
        // also keeps a reused solver's answer independent of the problems before it
        // (clarabel equilibrates once, at setup); no presolve (nothing to remove, and
        // it forbids data updates); no iterative refinement of the 7x7 KKT solves
        // (a fifth of the time, and the answer is as accurate without it).
        let mut settings = self.settings()?;
        settings.presolve_enable = false;
        settings.equilibrate_enable = false;
        settings.iterative_refinement_enable = false;
        DefaultSolver::new(&pmat, &c, &amat, bv, &cones, settings)
            .map_err(|e| failed(format!("clarabel setup: {e:?}")))
    }

    /// Voltage candidates from a solved one-patch cone program; the best is kept.
    fn soc_solution(
        &self,
        prep: &Prepared,
        solver: &DefaultSolver<f64>,
    ) -> Result<Conic, SolveError> {
        let (a, b) = (&prep.a, &prep.b);
        let limited = prep.limited[0];
        let sol = &solver.solution;
        let status = map_status(sol.status)?;
        let t = sol.x[0];
        let mu = if limited { sol.x[1].max(0.0) } else { 0.0 };
        let p = t * b[(0, 0)].re - a[(0, 0)].re + mu;
        let r = t * b[(1, 1)].re - a[(1, 1)].re - mu;
        let q = b[(0, 1)] * t - a[(0, 1)];
        let y = &sol.z;
        let mut cands: Vec<c64> = Vec::new();
        if p.abs() > 0.0 {
            cands.push(-q / p);
        }
        if q.norm() > 0.0 {
            cands.push(-r / q.conj());
        }
        if (y[0] - y[1]).abs() > 0.0 {
            cands.push(c64::new(y[2], y[3]) / (y[0] - y[1]));
        }
        if limited && mu > 0.0 {
            // Active limit: |w| = 1 at the optimum. Where the optimal M vanishes
            // (repeated top eigenvalue) the rows and Z carry only a phase, or none.
            let mut unit: Vec<c64> = cands
                .iter()
                .filter(|v| v.norm() > 0.0)
                .map(|v| v / v.norm())
                .collect();
            if y[2] != 0.0 || y[3] != 0.0 {
                unit.push(c64::new(y[2], y[3]) / c64::new(y[2], y[3]).norm());
            }
            unit.push(c64::new(1.0, 0.0));
            cands.extend(unit);
        }
        let best = cands
            .into_iter()
            .filter(|v| v.re.is_finite() && v.im.is_finite())
            .map(|v| {
                let v = if limited && v.norm() > 1.0 {
                    v / v.norm()
                } else {
                    v
                };
                let z = [v, c64::new(1.0, 0.0)];
                (v, form(a, &z) / form(b, &z))
            })
            .max_by(|x, y| x.1.total_cmp(&y.1))
            .ok_or_else(|| failed("no voltage recoverable from the conic solution"))?;
        let mus = if limited { vec![mu] } else { vec![] };
        let note = format!(
            "second-order cone (one patch), clarabel status {:?}, t = {t:e}, mu = {mu:e}",
            sol.status
        );
        Ok((vec![best.0], mus, status, sol.iterations as usize, note))
    }

    #[cfg(not(feature = "sdp"))]
    fn solve_sdp(&self, prep: &Prepared) -> Result<Conic, SolveError> {
        Err(SolveError::Unsupported {
            solver: NAME.into(),
            reason: format!(
                "{} patches need the PSD cone: build acld-multi with the cargo feature `sdp`",
                prep.m()
            ),
        })
    }

    /// Any patch count: the Shor relaxation on clarabel's PSD cone (real embedding).
    #[cfg(feature = "sdp")]
    fn solve_sdp(&self, prep: &Prepared) -> Result<Conic, SolveError> {
        use crate::linalg::heig_desc;
        let (a, b) = (&prep.a, &prep.b);
        let n1 = prep.m() + 1;
        let last = n1 - 1;
        // Variables: Re Z_ij (i <= j), then Im Z_ij (i < j).
        let mut vars: Vec<(usize, usize, bool)> = Vec::new();
        for j in 0..n1 {
            for i in 0..=j {
                vars.push((i, j, false));
            }
        }
        for j in 0..n1 {
            for i in 0..j {
                vars.push((i, j, true));
            }
        }
        let nx = vars.len();
        // tr(M E_p) for the Hermitian basis matrix E_p of each variable.
        let lin = |m: &Mat<c64>| -> Vec<f64> {
            vars.iter()
                .map(|&(i, j, im)| match (i == j, im) {
                    (true, _) => m[(i, i)].re,
                    (false, false) => 2.0 * m[(i, j)].re,
                    (false, true) => 2.0 * m[(i, j)].im,
                })
                .collect()
        };
        // The objective is scaled to unit trace of A (eta ~ 1e-2 otherwise
        // leaves it small against the constraints); the multipliers are scaled back.
        let atr: f64 = (0..n1).map(|i| a[(i, i)].re).sum::<f64>().max(1e-300);
        let c: Vec<f64> = lin(a).into_iter().map(|v| -v / atr).collect();
        let mut rows: Vec<Vec<f64>> = Vec::new();
        let mut bv: Vec<f64> = Vec::new();
        let mut cones = Vec::new();
        // tr(B Z) = 1.
        rows.push(lin(b));
        bv.push(1.0);
        cones.push(SupportedConeT::ZeroConeT(1));
        // Z_nn - Z_kk >= 0 for each limited patch.
        let lim = prep.limited_indices();
        let diag_var = |k: usize| vars.iter().position(|&v| v == (k, k, false)).unwrap();
        for &k in &lim {
            let mut row = vec![0.0; nx];
            row[diag_var(k)] = 1.0;
            row[diag_var(last)] = -1.0;
            rows.push(row);
            bv.push(0.0);
        }
        if !lim.is_empty() {
            cones.push(SupportedConeT::NonnegativeConeT(lim.len()));
        }
        // svec of the real embedding E = [[X, -Y], [Y, X]] (upper triangle by
        // columns, off-diagonal entries times sqrt 2): s = -A x.
        let big = 2 * n1;
        let sq2 = std::f64::consts::SQRT_2;
        let mut svec_rows = vec![vec![0.0; nx]; big * (big + 1) / 2];
        for (p, &(i, j, im)) in vars.iter().enumerate() {
            let mut e = vec![vec![0.0; big]; big];
            if !im {
                e[i][j] = 1.0;
                e[j][i] = 1.0;
                e[n1 + i][n1 + j] = 1.0;
                e[n1 + j][n1 + i] = 1.0;
            } else {
                // Y_ij = 1, Y_ji = -1: lower-left block Y, upper-right -Y.
                e[n1 + i][j] = 1.0;
                e[n1 + j][i] = -1.0;
                e[i][n1 + j] = -1.0;
                e[j][n1 + i] = 1.0;
            }
            let mut idx = 0;
            for cc in 0..big {
                for rr in 0..=cc {
                    let v = if rr == cc { e[rr][cc] } else { e[rr][cc] * sq2 };
                    svec_rows[idx][p] = -v;
                    idx += 1;
                }
            }
        }
        bv.extend(std::iter::repeat_n(0.0, svec_rows.len()));
        rows.extend(svec_rows);
        cones.push(SupportedConeT::PSDTriangleConeT(big));
        let amat = csc(&rows, nx);
        let pmat = CscMatrix::zeros((nx, nx));
        let mut solver = DefaultSolver::new(&pmat, &c, &amat, &bv, &cones, self.settings()?)
            .map_err(|e| failed(format!("clarabel setup: {e:?}")))?;
        solver.solve();
        let sol = &solver.solution;
        let status = map_status(sol.status)?;
        let mut z = Mat::<c64>::zeros(n1, n1);
        for (p, &(i, j, im)) in vars.iter().enumerate() {
            if !im {
                z[(i, j)].re = sol.x[p];
                z[(j, i)].re = sol.x[p];
            } else {
                z[(i, j)].im = sol.x[p];
                z[(j, i)].im = -sol.x[p];
            }
        }
        let (zv, zu) = heig_desc(&z)?;
        let mu: Vec<f64> = (0..lim.len())
            .map(|k| sol.z[1 + k].max(0.0) * atr)
            .collect();
        // Rank reduction of Z (needed where the top eigenvalue of the dual is
        // repeated): keep tr(B Z) and the active limits, as in the dual backend.
        let sig: Vec<usize> = (0..n1).filter(|&j| zv[j] > 1e-7 * zv[0]).collect();
        let ub = Mat::from_fn(n1, sig.len(), |i, jj| zu[(i, sig[jj])]);
        let w0: Vec<f64> = sig.iter().map(|&j| zv[j]).collect();
        let mut eq = vec![b.clone()];
        let mut ineq = Vec::new();
        for (k, &kk) in lim.iter().enumerate() {
            let mut d = Mat::<c64>::zeros(n1, n1);
            d[(kk, kk)] = c64::new(1.0, 0.0);
            d[(last, last)] = c64::new(-1.0, 0.0);
            let slack = z[(last, last)].re - z[(kk, kk)].re;
            if mu[k] >= slack {
                eq.push(d);
            } else {
                ineq.push(d);
            }
        }
        let mut targets = vec![0.0; eq.len()];
        targets[0] = 1.0;
        let f = crate::dual::feasible_factor(&ub, &w0, &eq, &targets)?;
        let rank_before = f.ncols();
        let f = crate::dual::purify(f, eq, ineq);
        let rank_after = f.ncols();
        let zr = Mat::from_fn(n1, n1, |i, j| {
            (0..f.ncols())
                .map(|l| f[(i, l)] * f[(j, l)].conj())
                .sum::<c64>()
        });
        let (_, zu) = heig_desc(&zr)?;
        let x: Vec<c64> = (0..n1).map(|i| zu[(i, 0)]).collect();
        if acld_core::pencil::at_infinity(x[last].norm()) {
            return Err(failed("the top eigenvector of Z has z_n = 0"));
        }
        let w = prep.w_of_z(&x);
        let ratio = if zv[0] > 0.0 {
            zv.get(1).copied().unwrap_or(0.0) / zv[0]
        } else {
            f64::NAN
        };
        let note = format!(
            "Shor relaxation on the PSD cone ({big}x{big} real embedding), clarabel status {:?}, \
             second/first eigenvalue of Z {ratio:e} (rank {rank_before} reduced to {rank_after}), mu = {mu:?}",
            sol.status
        );
        Ok((w, mu, status, sol.iterations as usize, note))
    }
}
