//! The control problem at one frequency and the solver trait (Eqs. 19-23).
//!
//! With `z = [V_1 .. V_n, 1]` the dissipated energy per cycle is `z^H A z` and the
//! reference strain energy is `z^H B z`, so the loss factor is the generalized
//! Rayleigh quotient `eta(z) = z^H A z / (2 pi z^H B z)` (Eq. 20). A backend
//! ([`VoltageSolver`]) takes a [`ControlProblem`] and returns a [`ControlSolution`]
//! or a typed [`SolveError`]; it never returns NaN.

use faer::Mat;
use num_complex::Complex64 as c64;
use std::f64::consts::PI;
use thiserror::Error;

/// The Hermitian pencil `(A, B)` at one frequency, with optional voltage limits
/// and an optional start. `A` and `B` are `(n+1) x (n+1)`; index `n` is the
/// constant 1 of `z` (the external load), indices `0..n` are the patch voltages.
#[derive(Clone, Debug)]
pub struct ControlProblem {
    /// Angular frequency, rad/s (for diagnostics only).
    pub omega: f64,
    /// Dissipation form `A = T^H (sum_k pi G'' K_G^k) T` (J per cycle per V^2).
    pub dissipation: Mat<c64>,
    /// Reference-energy form `B = T^H (K_b / 2) T` (J per V^2).
    pub reference: Mat<c64>,
    /// Per-patch amplitude limits `|V_k| <= max_voltage[k]` (V), if any.
    pub max_voltage: Option<Vec<f64>>,
    /// A start for iterative backends (V); the passive `V = 0` when absent.
    pub start: Option<Vec<c64>>,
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
        with_z(voltages, |z| {
            rayleigh(&self.dissipation, &self.reference, z) / (2.0 * PI)
        })
    }

    /// Dissipated energy per cycle `z^H A z` (J) and reference energy `z^H B z` (J).
    pub fn energies(&self, voltages: &[c64]) -> (f64, f64) {
        with_z(voltages, |z| {
            (
                hermitian_form(&self.dissipation, z),
                hermitian_form(&self.reference, z),
            )
        })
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

    /// Checks that `solver` can honour this problem (patch count, limits); a
    /// clear [`SolveError::Unsupported`] otherwise, never a silent fallback.
    pub fn check_supported(&self, solver: &dyn VoltageSolver) -> Result<(), SolveError> {
        let caps = solver.capabilities();
        let n = self.n_patches();
        if let Some(max) = caps.max_patches {
            if n > max {
                return Err(SolveError::Unsupported {
                    solver: solver.name().into(),
                    reason: format!("it handles at most {max} patch(es), the layout has {n}"),
                });
            }
        }
        if self.max_voltage.is_some() && !caps.voltage_limits {
            return Err(SolveError::Unsupported {
                solver: solver.name().into(),
                reason: "it does not honour voltage limits (use `dual` or `clarabel`)".into(),
            });
        }
        Ok(())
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

/// `z^H M z` (real part; `M` Hermitian).
pub fn hermitian_form(m: &Mat<c64>, z: &[c64]) -> f64 {
    let mut s = c64::new(0.0, 0.0);
    for i in 0..z.len() {
        let mut row = c64::new(0.0, 0.0);
        for (j, zj) in z.iter().enumerate() {
            row += m[(i, j)] * zj;
        }
        s += z[i].conj() * row;
    }
    s.re
}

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

/// What a backend can do: checked by [`ControlProblem::check_supported`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Capabilities {
    /// Largest patch count it handles (`None`: any).
    pub max_patches: Option<usize>,
    /// Whether it honours `max_voltage`.
    pub voltage_limits: bool,
}

/// A control-voltage backend. Implement this in your own crate to plug in a
/// solver; the CLI and the sweep take any `&dyn VoltageSolver`.
pub trait VoltageSolver: Send + Sync {
    /// Short name, as given to `--solver`.
    fn name(&self) -> &'static str;
    /// What the backend can honour.
    fn capabilities(&self) -> Capabilities;
    /// Solves one problem. Implementations should call
    /// [`ControlProblem::check_supported`] first.
    fn solve(&self, problem: &ControlProblem) -> Result<ControlSolution, SolveError>;
}
