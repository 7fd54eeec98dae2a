//! The control problem at one frequency and the solver trait (Eqs. 19-23).
//!
//! With `z = [V_1 .. V_n, 1]` the dissipated energy per cycle is `z^H A z` and the
//! reference strain energy is `z^H B z`, so the loss factor is the generalized
//! Rayleigh quotient `eta(z) = z^H A z / (2 pi z^H B z)` (Eq. 20). A backend
//! ([`VoltageSolver`]) takes a [`ControlProblem`] (the pencil), [`SolveOptions`]
//! (limits, start) and a caller-owned [`SolverWorkspace`], and returns a [`ControlSolution`]
//! or a typed [`SolveError`]; it never returns NaN.

use faer::Mat;
use num_complex::Complex64 as c64;
use std::f64::consts::PI;
use thiserror::Error;

/// The Hermitian pencil `(A, B)` at one frequency. `A` and `B` are `(n+1) x (n+1)`;
/// index `n` is the constant 1 of `z` (the external load), indices `0..n` are the
/// patch voltages. What a solve may use besides the pencil (limits, a start) is in
/// [`SolveOptions`]; its linear algebra (validation, whitening, the verdicts) in
/// [`crate::pencil`].
#[derive(Clone, Debug)]
pub struct ControlProblem {
    /// Angular frequency, rad/s (for diagnostics only).
    pub omega: f64,
    /// Dissipation form `A = T^H (sum_k pi G'' K_G^k) T` (J per cycle per V^2).
    pub dissipation: Mat<c64>,
    /// Reference-energy form `B = T^H (K_b / 2) T` (J per V^2).
    pub reference: Mat<c64>,
}

/// What a solve may use besides the pencil: voltage limits and a start.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SolveOptions {
    /// Per-patch amplitude limits `|V_k| <= max_voltage[k]` (V, `+inf` for none), if any.
    pub max_voltage: Option<Vec<f64>>,
    /// A start for iterative backends (V); the passive `V = 0` when absent.
    pub start: Option<Vec<c64>>,
}

impl SolveOptions {
    /// No limits, no start.
    pub const fn unlimited() -> Self {
        Self {
            max_voltage: None,
            start: None,
        }
    }

    /// Per-patch limits (V), `+inf` for an unlimited patch.
    pub fn with_limits(max_voltage: Option<Vec<f64>>) -> Self {
        Self {
            max_voltage,
            start: None,
        }
    }

    /// The limit of patch `k` (`+inf` for none).
    pub fn limit(&self, k: usize) -> f64 {
        self.max_voltage
            .as_ref()
            .and_then(|v| v.get(k).copied())
            .unwrap_or(f64::INFINITY)
    }

    /// Whether some patch has a finite limit (a limit of 0 counts: it holds the patch at 0).
    pub fn any_finite_limit(&self) -> bool {
        self.max_voltage
            .as_ref()
            .is_some_and(|v| v.iter().any(|x| x.is_finite()))
    }
}

/// Scratch owned by the caller of [`VoltageSolver::solve`] (as faer's scratch): one
/// per thread, reused from point to point, so that a backend keeps its buffers,
/// matrices and solvers between solves instead of allocating them per point.
/// Each backend keeps its own state, by type ([`SolverWorkspace::state`]); one
/// workspace serves any number of backends.
#[derive(Default)]
pub struct SolverWorkspace {
    states: Vec<Box<dyn std::any::Any + Send>>,
}

impl std::fmt::Debug for SolverWorkspace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SolverWorkspace")
            .field("states", &self.states.len())
            .finish()
    }
}

impl SolverWorkspace {
    /// An empty workspace; backends fill it on first use.
    pub fn new() -> Self {
        Self::default()
    }

    /// The backend state of type `T`, created with `T::default()` on first use and
    /// kept for the next solve. A backend names its own private type, so states of
    /// different backends never meet.
    pub fn state<T: std::any::Any + Send + Default>(&mut self) -> &mut T {
        let pos = match self.states.iter().position(|s| s.is::<T>()) {
            Some(i) => i,
            None => {
                self.states.push(Box::new(T::default()));
                self.states.len() - 1
            }
        };
        self.states[pos]
            .downcast_mut::<T>()
            .expect("the state at this position has type T")
    }
}

impl ControlProblem {
    /// Number of patches `n`.
    pub fn n_patches(&self) -> usize {
        self.dissipation.nrows() - 1
    }

    /// `z = [V, 1]`.
    pub fn z_of(&self, voltages: &[c64]) -> Vec<c64> {
        let mut z = voltages.to_vec();
        z.push(c64::new(1.0, 0.0));
        z
    }

    /// Loss factor `z^H A z / (2 pi z^H B z)` for a voltage vector (Eq. 20).
    pub fn loss_factor(&self, voltages: &[c64]) -> f64 {
        assert_eq!(voltages.len(), self.n_patches(), "one voltage per patch");
        crate::pencil::loss_factor_at(&self.dissipation, &self.reference, voltages)
    }

    /// Dissipated energy per cycle `z^H A z` (J) and reference energy `z^H B z` (J).
    pub fn energies(&self, voltages: &[c64]) -> (f64, f64) {
        (
            crate::pencil::form_at(&self.dissipation, voltages),
            crate::pencil::form_at(&self.reference, voltages),
        )
    }

    /// Wirtinger gradient `d eta / d V*` (one entry per patch), Eq. 22 divided by `U^2`.
    pub fn gradient(&self, voltages: &[c64]) -> Vec<c64> {
        let z = self.z_of(voltages);
        let n = self.n_patches();
        let num = hermitian_form(&self.dissipation, &z);
        let den = hermitian_form(&self.reference, &z);
        let r = num / den;
        (0..n)
            .map(|i| {
                let mut az = c64::new(0.0, 0.0);
                let mut bz = c64::new(0.0, 0.0);
                for (j, zj) in z.iter().enumerate() {
                    az += self.dissipation[(i, j)] * zj;
                    bz += self.reference[(i, j)] * zj;
                }
                (az - bz * r) / den / (2.0 * PI)
            })
            .collect()
    }

    /// The Hermitian second variation `H_ij = d^2 eta / dV_i* dV_j` at `voltages`, so that
    /// the second-order change of eta is `dV^H H dV`
    /// (Fig. 12). At a critical point it is `(A_VV - r B_VV) / (2 pi z^H B z)`;
    /// elsewhere the gradient terms are included. Row-major `n x n`.
    pub fn second_variation(&self, voltages: &[c64]) -> Vec<Vec<c64>> {
        let n = self.n_patches();
        let mut h = vec![c64::new(0.0, 0.0); n * n];
        self.second_variation_into(voltages, &mut h);
        h.chunks(n.max(1)).take(n).map(<[c64]>::to_vec).collect()
    }

    /// [`ControlProblem::second_variation`] into `out` (row-major `n x n`);
    /// allocates nothing below [`STACK_PATCHES`] patches.
    pub fn second_variation_into(&self, voltages: &[c64], out: &mut [c64]) {
        let n = self.n_patches();
        assert_eq!(out.len(), n * n, "n x n entries");
        with_z(voltages, |z| {
            let (a, b) = (&self.dissipation, &self.reference);
            let den = hermitian_form(b, z);
            let r = hermitian_form(a, z) / den;
            let row = |m: &Mat<c64>, i: usize| -> c64 { (0..=n).map(|j| m[(i, j)] * z[j]).sum() };
            // bz_i, then g_i = ((A z)_i - bz_i r) / den, in one buffer of 2n.
            with_buffer(2 * n, |buf| {
                let (bz, g) = buf.split_at_mut(n);
                for i in 0..n {
                    bz[i] = row(b, i);
                    g[i] = (row(a, i) - bz[i] * r) / den;
                }
                for i in 0..n {
                    for j in 0..n {
                        out[i * n + j] =
                            (a[(i, j)] - b[(i, j)] * r - g[j].conj() * bz[i] - g[i] * bz[j].conj())
                                / den
                                / (2.0 * PI);
                    }
                }
            })
        })
    }
}

/// Patch counts below which the per-evaluation vectors (`z = [V, 1]` and the
/// like) live on the stack: the loss factor is evaluated several times per
/// frequency point.
pub const STACK_PATCHES: usize = 16;

/// `f(z)` with `z = [V, 1]`, on the stack below [`STACK_PATCHES`] patches.
pub fn with_z<R>(voltages: &[c64], f: impl FnOnce(&[c64]) -> R) -> R {
    let n = voltages.len();
    if n < STACK_PATCHES {
        let mut buf = [c64::new(0.0, 0.0); STACK_PATCHES];
        buf[..n].copy_from_slice(voltages);
        buf[n] = c64::new(1.0, 0.0);
        f(&buf[..=n])
    } else {
        let mut z = voltages.to_vec();
        z.push(c64::new(1.0, 0.0));
        f(&z)
    }
}

/// `f` on `len` zeroed scratch values, on the stack up to `2 STACK_PATCHES`.
fn with_buffer<R>(len: usize, f: impl FnOnce(&mut [c64]) -> R) -> R {
    if len <= 2 * STACK_PATCHES {
        let mut buf = [c64::new(0.0, 0.0); 2 * STACK_PATCHES];
        f(&mut buf[..len])
    } else {
        f(&mut vec![c64::new(0.0, 0.0); len])
    }
}

pub use crate::pencil::hermitian_form;

/// `z^H A z / z^H B z`.
pub fn rayleigh(a: &Mat<c64>, b: &Mat<c64>, z: &[c64]) -> f64 {
    hermitian_form(a, z) / hermitian_form(b, z)
}

/// How a solve ended (after clarabel's status enum).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SolveStatus {
    /// Converged to the requested accuracy (or exact).
    Solved,
    /// Converged to a reduced accuracy; the diagnostics say how far.
    AlmostSolved,
}

/// What a backend reports besides the answer.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Diagnostics {
    /// Iterations used (0 for closed forms).
    pub iterations: usize,
    /// Final residual: gradient norm for Newton, relative eigen residual for eigen.
    pub residual: f64,
    /// Dual bound minus recovered primal loss factor, where the backend has a certificate.
    pub certificate_gap: Option<f64>,
    /// Free-form note (e.g. which root was taken).
    pub note: Option<String>,
}

/// A backend's answer: voltages (V, complex amplitudes), loss factor, status.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ControlSolution {
    /// One complex voltage amplitude per patch (V).
    pub voltages: Vec<c64>,
    /// The loss factor at those voltages.
    pub loss_factor: f64,
    /// How the solve ended.
    pub status: SolveStatus,
    /// Iterations, residual, certificate.
    pub diagnostics: Diagnostics,
}

/// Numerical trouble in a control solve, reported as such.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SolveError {
    /// The pencil or the options are malformed (shapes, non-finite or non-Hermitian
    /// entries, a limit per patch that is not `>= 0`).
    #[error("`{solver}` refused the problem: {reason}")]
    InvalidProblem {
        /// Backend name.
        solver: String,
        /// What is wrong, in words.
        reason: String,
    },
    /// The backend cannot honour the request.
    #[error("solver `{solver}` cannot solve this problem: {reason}")]
    Unsupported {
        /// Backend name.
        solver: String,
        /// Why.
        reason: String,
    },
    /// `B` is singular: some voltage nulls the host's bending and the loss factor is unbounded.
    #[error("loss factor unbounded: the reference-energy form B is singular (smallest eigenvalue {min_eig:e} relative to the largest), so a control voltage can null the host's bending")]
    Unbounded {
        /// Smallest eigenvalue of B relative to its largest.
        min_eig: f64,
    },
    /// The maximizing direction has `z[n] = 0`: the supremum is approached only as |V| grows without bound.
    #[error("critical direction at infinity: the supremum loss factor {sup_loss_factor} is approached only as |V| grows without bound (|z_n| = {z_n:e})")]
    AtInfinity {
        /// The supremum of the loss factor.
        sup_loss_factor: f64,
        /// Relative magnitude of the last entry of the eigenvector.
        z_n: f64,
    },
    /// Repeated top eigenvalue: the maximizer is not unique.
    #[error("maximizer not unique: the top two critical loss factors coincide ({loss_factor})")]
    NotUnique {
        /// The common loss factor.
        loss_factor: f64,
    },
    /// An iterative backend stopped without converging.
    #[error("`{solver}` did not converge after {iterations} iterations (last residual {residual:e}); tried: {tried}")]
    NoConvergence {
        /// Backend name.
        solver: String,
        /// Iterations used.
        iterations: usize,
        /// Last residual.
        residual: f64,
        /// What was tried, in words.
        tried: String,
    },
    /// The constrained problem is infeasible or the conic solver stalled.
    #[error("`{solver}` failed: {status}")]
    Failed {
        /// Backend name.
        solver: String,
        /// The backend's own status, in words.
        status: String,
    },
}

/// What a backend can do: checked by [`VoltageSolver::check_supported`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Capabilities {
    /// Largest patch count it handles (`None`: any).
    pub max_patches: Option<usize>,
    /// Whether it honours `max_voltage`.
    pub voltage_limits: bool,
}

/// A control-voltage backend. Implement this in your own crate to plug in a
/// solver; the CLI and the sweep take any `&dyn VoltageSolver`.
///
/// Callers use [`solve`](VoltageSolver::solve), which validates the pencil and the
/// options ([`crate::pencil::validate`]) and checks the [`capabilities`](VoltageSolver::capabilities)
/// before it calls [`solve_supported`](VoltageSolver::solve_supported), the one
/// method a backend writes: it may take the problem as well formed and within its
/// capabilities.
pub trait VoltageSolver: Send + Sync {
    /// Short name, as given to `--solver`.
    fn name(&self) -> &'static str;

    /// What the backend can honour.
    fn capabilities(&self) -> Capabilities;

    /// Solves a problem that [`check_supported`](VoltageSolver::check_supported)
    /// accepted, with `ws` for scratch (kept by the caller between solves).
    fn solve_supported(
        &self,
        problem: &ControlProblem,
        options: &SolveOptions,
        ws: &mut SolverWorkspace,
    ) -> Result<ControlSolution, SolveError>;

    /// Checks the pencil and the options ([`crate::pencil::validate`]: shapes,
    /// finiteness, Hermitian symmetry, one limit `>= 0` per patch) and that this
    /// backend can honour them (patch count, limits): a clear
    /// [`SolveError::InvalidProblem`] or [`SolveError::Unsupported`], never a silent fallback.
    fn check_supported(
        &self,
        problem: &ControlProblem,
        options: &SolveOptions,
    ) -> Result<(), SolveError> {
        let n = crate::pencil::validate(problem, options, self.name())?;
        let caps = self.capabilities();
        if let Some(max) = caps.max_patches {
            if n > max {
                return Err(SolveError::Unsupported {
                    solver: self.name().into(),
                    reason: format!("it handles at most {max} patch(es), the layout has {n}"),
                });
            }
        }
        if options.max_voltage.is_some() && !caps.voltage_limits {
            return Err(SolveError::Unsupported {
                solver: self.name().into(),
                reason: "it does not honour voltage limits (use `dual` or `clarabel`)".into(),
            });
        }
        Ok(())
    }

    /// Checks the problem ([`check_supported`](VoltageSolver::check_supported)),
    /// then solves it ([`solve_supported`](VoltageSolver::solve_supported)).
    fn solve(
        &self,
        problem: &ControlProblem,
        options: &SolveOptions,
        ws: &mut SolverWorkspace,
    ) -> Result<ControlSolution, SolveError> {
        self.check_supported(problem, options)?;
        self.solve_supported(problem, options, ws)
    }

    /// [`solve`](VoltageSolver::solve) with a fresh workspace: for a single problem
    /// (it allocates the workspace; a loop over frequencies keeps one and calls `solve`).
    fn solve_once(
        &self,
        problem: &ControlProblem,
        options: &SolveOptions,
    ) -> Result<ControlSolution, SolveError> {
        self.solve(problem, options, &mut SolverWorkspace::new())
    }
}
