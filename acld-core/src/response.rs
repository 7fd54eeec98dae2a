//! The response at one frequency (Eq. 15): `T = [Fc | Ex] = Z^-1 [g | f]`, then
//! the pencil `(A, B)` of the control problem.
//!
//! `Z` is solved by the cheapest exact route that applies:
//! - a bare beam is diagonal in its modes;
//! - with patches, `Z` is an arrow with diagonal patch blocks: the
//!   patch unknowns are eliminated by their diagonal pivots (threshold pivoting,
//!   [`PATCH_PIVOT_THRESHOLD`]) and only the `N5 x N5` Schur complement is factored;
//! - otherwise (a patch pivot refused) one LU with partial pivoting of the whole
//!   `Z`: in place on split rows up to [`UNBLOCKED_MAX_DOF`] unknowns, faer's
//!   blocked LU above.
//!
//! The caller owns a [`Workspace`] (after faer): [`Model::respond`] writes into it
//! and allocates nothing. The kernels (elimination, back substitution, the forms
//! `T^H K T`, SIMD) are in `response/dynamic_stiffness.rs`; this file is the physics and the
//! choice of route.

mod dynamic_stiffness;

use crate::assembly::{ModalBasis, Model};
use crate::control::{
    ControlProblem, ControlSolution, SolveError, SolveOptions, SolverWorkspace, VoltageSolver,
};
use crate::error::{AcldError, Result};
use crate::fe::FeWorkspace;
use dynamic_stiffness::{
    add_form, add_scaled, factor_blocked, fused_base, hermitian, write_columns, ArrowBack,
    ArrowSolve, Assemble, BackSubstitute, Eliminate, Pencil,
};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::{Mat, Par};
use num_complex::Complex64 as c64;
use pulp::Simd;
use std::f64::consts::PI;

/// Smallest LU pivot, relative to the largest, below which the dynamic stiffness
/// is reported singular rather than solved.
pub const SINGULAR_PIVOT: f64 = 1e-14;

/// For an undamped system (`eta_b = 0`, every `G'' = 0`), the relative distance
/// `|omega^2 / lambda - 1|` to an undamped eigenvalue below which the dynamic
/// stiffness is reported singular. LU pivots do not show this case reliably.
pub const UNDAMPED_RESONANCE_GAP: f64 = 1e-8;

/// Threshold pivoting for the patch-first elimination: a patch unknown's diagonal
/// `d_i` is used as its pivot only if `|d_i| >= PATCH_PIVOT_THRESHOLD * max |Z_mi|`
/// over its column, so that the Schur update grows entries by at most `1 + 1 /
/// threshold`; otherwise the whole `Z` is factored with partial pivoting instead.
pub const PATCH_PIVOT_THRESHOLD: f64 = 0.1;

/// Everything that changes with frequency, owned by the caller and reused.
///
/// The dynamic stiffness is assembled row-major with split real and imaginary
/// parts, augmented by the right-hand sides (`[Z | g_1 .. g_n f_ext]`,
/// `n x (n + cols)`, rows padded to whole SIMD lanes), so that each block is one
/// contiguous update; it is then eliminated in place (or copied to faer's LU).
/// The patch-first route uses only the leading `N5` rows, with their own stride.
pub struct Workspace {
    /// Real parts of `[Z | rhs]`, row-major, row stride [`row_stride`].
    re: Vec<f64>,
    /// Imaginary parts of `[Z | rhs]`.
    im: Vec<f64>,
    /// `Z`, then its LU factors (faer).
    lu: Mat<c64>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    buf: MemBuffer,
    /// The solution columns, real parts (`n x cols`, column-major) then imaginary parts.
    column: Vec<f64>,
    /// `1 / d_i` of the patch unknowns (patch-first elimination), real and imaginary parts.
    inv_re: Vec<f64>,
    inv_im: Vec<f64>,
    /// Per-patch scalars of the patch-first elimination (`8 (N3 + 1)`).
    arrow_scratch: Vec<f64>,
    /// The rows of `T` for one patch's `K_G^k` block, then `K^k T` (compact,
    /// column-major `s x cols`, real parts then imaginary parts).
    gather: Vec<f64>,
    product: Vec<f64>,
    response: Response,
    problem: ControlProblem,
    /// The layout's voltage limits, no start.
    options: SolveOptions,
    /// The control backends' scratch, kept from point to point.
    solver: SolverWorkspace,
    /// The finite elements' buffers, with `method = "elements"`.
    fe: Option<FeWorkspace>,
}

/// `q = T z` with `T = [Fc | Ex]` and `z = [V, 1]` at one frequency.
#[derive(Debug, Clone)]
pub struct Response {
    /// Angular frequency (rad/s).
    pub omega: f64,
    /// Shear modulus of each patch at `omega` (Pa).
    pub moduli: Vec<c64>,
    /// `T = [Fc | Ex]`: column k is the response to 1 V on patch k, the last column
    /// the response to the external load alone.
    pub transfer: Mat<c64>,
}

impl Response {
    /// Modal amplitudes `q = Fc V + Ex` for the voltages `v` (V), written into `q`.
    pub fn amplitudes_into(&self, v: &[c64], q: &mut [c64]) {
        let t = &self.transfer;
        let n = v.len();
        assert_eq!(n + 1, t.ncols(), "one voltage per patch");
        // Column by column (contiguous), in the same order of additions as row by row.
        q.copy_from_slice(t.col_as_slice(n));
        for (k, vk) in v.iter().enumerate() {
            for (qi, tk) in q.iter_mut().zip(t.col_as_slice(k)) {
                *qi += tk * vk;
            }
        }
    }

    /// Modal amplitudes `q` for the voltages `v` (allocates).
    pub fn amplitudes(&self, v: &[c64]) -> Vec<c64> {
        let mut q = vec![c64::new(0.0, 0.0); self.transfer.nrows()];
        self.amplitudes_into(v, &mut q);
        q
    }
}

impl Workspace {
    /// The last response computed by [`Model::respond`].
    pub fn response(&self) -> &Response {
        &self.response
    }
    /// The control problem (pencil) of the last response.
    pub fn problem(&self) -> &ControlProblem {
        &self.problem
    }
    /// Mutable access to the pencil.
    pub fn problem_mut(&mut self) -> &mut ControlProblem {
        &mut self.problem
    }
    /// The solve options of the layout: its voltage limits, no start.
    pub fn options(&self) -> &SolveOptions {
        &self.options
    }
    /// Mutable access to the solve options, e.g. to set a start.
    pub fn options_mut(&mut self) -> &mut SolveOptions {
        &mut self.options
    }
    /// Solves the last response's control problem with `solver` under the layout's
    /// options, with this workspace's solver scratch (no allocation per point for
    /// the built-in one-patch backends).
    pub fn solve(&mut self, solver: &dyn VoltageSolver) -> Result<ControlSolution, SolveError> {
        solver.solve(&self.problem, &self.options, &mut self.solver)
    }
    /// [`Workspace::solve`] with other options (e.g. without the limits).
    pub fn solve_with(
        &mut self,
        solver: &dyn VoltageSolver,
        options: &SolveOptions,
    ) -> Result<ControlSolution, SolveError> {
        solver.solve(&self.problem, options, &mut self.solver)
    }
}

/// Row stride of `[Z | rhs]`: `n + cols` rounded up to a multiple of 4, so that
/// `dynamic_stiffness::eliminate`'s row updates run in whole SIMD lanes (the padding stays zero).
pub(crate) fn row_stride(n: usize, cols: usize) -> usize {
    (n + cols).div_ceil(4) * 4
}

impl Model {
    /// A workspace sized for this model.
    pub fn workspace(&self) -> Workspace {
        let mut ws = self.modal_workspace();
        if let Some(fe) = self.elements() {
            let cols = self.n_patches() + 1;
            ws.response.transfer = Mat::zeros(fe.n_dof(), cols);
            ws.fe = Some(fe.workspace());
        }
        ws
    }

    /// A workspace for the assumed modes.
    fn modal_workspace(&self) -> Workspace {
        let n = self.n_modal_dof();
        let cols = self.n_patches() + 1;
        let s = self
            .hot
            .shear_rows
            .first()
            .map_or(self.n_flexural(), |r| r.len())
            .max(self.n_flexural());
        let stride = row_stride(n, cols);
        Workspace {
            re: vec![0.0; n * stride],
            im: vec![0.0; n * stride],
            lu: Mat::zeros(n, n),
            perm: vec![0; n],
            perm_inv: vec![0; n],
            column: vec![0.0; 2 * n * cols],
            inv_re: vec![0.0; n - self.n_flexural()],
            inv_im: vec![0.0; n - self.n_flexural()],
            arrow_scratch: vec![0.0; 8 * (self.n_longitudinal() + 1)],
            buf: MemBuffer::new(
                factor::lu_in_place_scratch::<usize, c64>(n, n, Par::Seq, Default::default()).or(
                    solve::solve_in_place_scratch::<usize, c64>(n, cols, Par::Seq),
                ),
            ),
            gather: vec![0.0; 2 * s * cols],
            product: vec![0.0; 2 * s * cols],
            response: Response {
                omega: 0.0,
                moduli: vec![c64::new(0.0, 0.0); cols - 1],
                transfer: Mat::zeros(n, cols),
            },
            problem: ControlProblem {
                omega: 0.0,
                dissipation: Mat::zeros(cols, cols),
                reference: Mat::zeros(cols, cols),
            },
            options: SolveOptions::with_limits(self.layout().max_voltages()),
            solver: SolverWorkspace::new(),
            fe: None,
        }
    }

    /// Solves the dynamics at `omega` (rad/s): the scaled sum, one LU (a modal solve
    /// for a bare beam), `Ex` and `Fc` (Eq. 15), then the pencil `A = T^H (sum_k pi G_k'' K_G^k) T`,
    /// `B = T^H (K_b / 2) T` (Eqs. 19, 21). Writes into `ws`; allocates nothing.
    pub fn respond(&self, omega: f64, ws: &mut Workspace) -> Result<()> {
        crate::layout::check_frequency("frequency", omega / (2.0 * PI))?;
        let np = self.n_patches();
        let cols = np + 1;
        self.try_moduli_into(omega, &mut ws.response.moduli)?;
        if let Some(fe) = self.elements() {
            return respond_elements(fe, omega, ws);
        }
        let hot = &self.hot;
        if let Some(modal) = &hot.modal {
            self.solve_modal(modal, omega, ws)?;
        } else if !self.solve_arrow(omega, ws)? {
            // A patch pivot below the threshold: the whole Z, partial pivoting.
            self.assemble(omega, ws);
            self.solve_lu(omega, ws)?;
        }
        ws.response.omega = omega;
        pulp::Arch::new().dispatch(Pencil {
            model: self,
            ws: &mut *ws,
        });
        debug_assert_eq!(ws.problem.dissipation.nrows(), cols);
        ws.problem.omega = omega;
        Ok(())
    }

    /// The pencil `A = T^H (sum_k pi G_k'' K_G^k) T`, `B = T^H (K_b / 2) T` (Eqs. 19, 21)
    /// of the transfer matrix in `ws`.
    #[inline(always)]
    fn pencil<S: Simd>(&self, simd: S, ws: &mut Workspace) {
        let hot = &self.hot;
        let n5 = self.n_flexural();
        let t = &ws.response.transfer;

        // A = sum_k pi G_k'' T_k^H K^k T_k and B = T_W^H (K_b / 2) T_W on the compact blocks.
        ws.problem.dissipation.fill(c64::new(0.0, 0.0));
        for ((kg, rows), g) in hot
            .shear
            .iter()
            .zip(&hot.shear_rows)
            .zip(&ws.response.moduli)
        {
            add_form(
                simd,
                &mut ws.problem.dissipation,
                kg,
                rows.iter().copied(),
                rows.len(),
                t,
                PI * g.im,
                &mut ws.gather,
                &mut ws.product,
            );
        }
        hermitian(&mut ws.problem.dissipation);
        ws.problem.reference.fill(c64::new(0.0, 0.0));
        add_form(
            simd,
            &mut ws.problem.reference,
            &hot.bending,
            0..n5,
            n5,
            t,
            0.5,
            &mut ws.gather,
            &mut ws.product,
        );
        hermitian(&mut ws.problem.reference);
    }

    /// `[Z | rhs]` into `ws`'s split rows, with
    /// `Z = K_e - w^2 M + j eta_b K_b + sum_k G_k K_G^k`: one fused pass over the
    /// padded constant part and `M`, then the shear blocks added row by row.
    pub(crate) fn assemble(&self, omega: f64, ws: &mut Workspace) {
        pulp::Arch::new().dispatch(Assemble {
            model: self,
            omega,
            ws,
        })
    }

    #[inline(always)]
    fn assemble_simd<S: Simd>(&self, simd: S, omega: f64, ws: &mut Workspace) {
        let n = self.n_modal_dof();
        let n5 = self.n_flexural();
        let hot = &self.hot;
        let width = hot.width;
        let nw2 = -omega * omega;
        fused_base(simd, &mut ws.re, &hot.base_re, &hot.mass, nw2);
        ws.im.copy_from_slice(&hot.base_im);
        for ((kg, rows), g) in hot
            .shear
            .iter()
            .zip(&hot.shear_rows)
            .zip(&ws.response.moduli)
        {
            // The block's rows: the flexural ones, then patch k's contiguous ones.
            let s = rows.len();
            let off = rows.get(n5).copied().unwrap_or(n);
            for (a, &i) in rows.iter().enumerate() {
                let krow = &kg[a * s..(a + 1) * s];
                let (zr, zi) = (
                    &mut ws.re[i * width..i * width + n],
                    &mut ws.im[i * width..i * width + n],
                );
                let (kw, kp) = krow.split_at(n5);
                add_scaled(simd, &mut zr[..n5], &mut zi[..n5], kw, *g);
                add_scaled(simd, &mut zr[off..], &mut zi[off..], kp, *g);
            }
        }
    }

    /// `T = Z^-1 [g | f]` by one LU with partial pivoting of the rows assembled in `ws`.
    fn solve_lu(&self, omega: f64, ws: &mut Workspace) -> Result<()> {
        self.solve_lu_with(omega, ws, self.n_modal_dof() <= UNBLOCKED_MAX_DOF)
    }

    /// [`Model::solve_lu`] by `dynamic_stiffness::eliminate` (`small`) or by faer's blocked LU.
    fn solve_lu_with(&self, omega: f64, ws: &mut Workspace, small: bool) -> Result<()> {
        let n = self.n_modal_dof();
        let cols = self.n_patches() + 1;
        let width = self.hot.width;
        // One LU with partial pivoting; `(smallest, largest)` pivot magnitude.
        let (lo, hi) = if small {
            pulp::Arch::new().dispatch(Eliminate {
                re: &mut ws.re,
                im: &mut ws.im,
                n,
                w: width,
            })
        } else {
            factor_blocked(ws, n, cols)
        };
        self.check_pivots(omega, lo, hi, &ws.response.moduli)?;
        let t = &mut ws.response.transfer;
        if small {
            let (xr, xi) = ws.column.split_at_mut(n * cols);
            pulp::Arch::new().dispatch(BackSubstitute {
                re: &ws.re,
                im: &ws.im,
                n,
                w: width,
                xr,
                xi,
            });
            write_columns(t, 0..n, xr, xi, n);
        } else {
            let stack = MemStack::new(&mut ws.buf);
            let perm = faer::perm::PermRef::new_checked(&ws.perm, &ws.perm_inv, n);
            solve::solve_in_place(
                ws.lu.as_ref(),
                ws.lu.as_ref(),
                perm,
                t.as_mut(),
                Par::Seq,
                stack,
            );
        }
        Ok(())
    }

    /// The singularity verdicts shared by every path: the pivot ratio, and for an
    /// undamped system the distance to its eigenvalues.
    fn check_pivots(&self, omega: f64, lo: f64, hi: f64, moduli: &[c64]) -> Result<()> {
        if lo.is_nan() || lo <= SINGULAR_PIVOT * hi {
            return Err(AcldError::SingularDynamicStiffness {
                freq_hz: omega / (2.0 * PI),
                pivot: lo / hi,
            });
        }
        if self.host_loss_factor() == 0.0 && moduli.iter().all(|g| g.im == 0.0) {
            // Undamped: Z = K(omega) - omega^2 M is real symmetric and singular exactly on
            // its eigenvalues (rare input; the eigen-decomposition allocates).
            let (vals, _) = self.undamped_eigen(omega)?;
            check_undamped_gap(omega, &vals)?;
        }
        Ok(())
    }

    /// `T` by the patch-first elimination of the arrow `Z` (see [`crate::assembly::Arrow`]): each
    /// patch unknown by its diagonal pivot, then the `N5 x N5` Schur complement
    /// `S = Z_WW - sum_k Z_Wk D_k^-1 Z_kW` by partial pivoting, then the patch rows
    /// back from the flexural ones. `Ok(false)` when a patch pivot fails
    /// [`PATCH_PIVOT_THRESHOLD`] (nothing is written to `T` then).
    fn solve_arrow(&self, omega: f64, ws: &mut Workspace) -> Result<bool> {
        let Some(arrow) = &self.hot.arrow else {
            return Ok(false);
        };
        let Some((lo, hi)) = pulp::Arch::new().dispatch(ArrowSolve {
            model: self,
            arrow,
            omega,
            ws: &mut *ws,
        }) else {
            return Ok(false);
        };
        self.check_pivots(omega, lo, hi, &ws.response.moduli)?;
        pulp::Arch::new().dispatch(ArrowBack {
            model: self,
            arrow,
            ws,
        });
        Ok(true)
    }

    /// `T = Phi D^-1 Phi^T f` with `D = (1 + j eta_b) Lambda - omega^2` (bare beam).
    fn solve_modal(&self, modal: &ModalBasis, omega: f64, ws: &mut Workspace) -> Result<()> {
        let n = self.n_modal_dof();
        let w2 = omega * omega;
        let eta_b = self.host_loss_factor();
        let d = |l: f64| c64::new(l - w2, eta_b * l);
        // The modal stiffnesses are the eigenvalues of Z in the M-metric: the same
        // relative singularity test as the LU pivots, and the undamped gap.
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        for &l in &modal.eigenvalues {
            let m = d(l).norm();
            lo = lo.min(m);
            hi = hi.max(m);
        }
        if lo.is_nan() || lo <= SINGULAR_PIVOT * hi {
            return Err(AcldError::SingularDynamicStiffness {
                freq_hz: omega / (2.0 * PI),
                pivot: lo / hi,
            });
        }
        if eta_b == 0.0 {
            check_undamped_gap(omega, &modal.eigenvalues)?;
        }
        let (yr, yi) = ws.column.split_at_mut(n);
        for (j, (&l, f)) in modal.eigenvalues.iter().zip(&modal.load).enumerate() {
            let y = f / d(l);
            (yr[j], yi[j]) = (y.re, y.im);
        }
        let t = &mut ws.response.transfer;
        for i in 0..n {
            let phi = &modal.shapes[i * n..(i + 1) * n];
            let (mut sr, mut si) = (0.0, 0.0);
            for ((p, a), b) in phi.iter().zip(&*yr).zip(&*yi) {
                sr += p * a;
                si += p * b;
            }
            t[(i, 0)] = c64::new(sr, si);
        }
        Ok(())
    }

    /// Convenience: the control problem at `omega` (allocates a workspace).
    pub fn control_problem(&self, omega: f64) -> Result<ControlProblem> {
        let mut ws = self.workspace();
        self.respond(omega, &mut ws)?;
        Ok(ws.problem)
    }

    /// A bare beam on finite elements solved through its modes: the host's kinetic
    /// energy of the response to the load (`q = Ex`) at `omega`, from the modal
    /// amplitudes without forming `T` ([`crate::fe::FiniteElements::bare_kinetic_energy`]);
    /// `ws`'s response and pencil are then not this frequency's. `None` for any
    /// other model (respond, then [`Model::kinetic_energy`]).
    pub fn bare_kinetic_energy(&self, omega: f64, ws: &mut Workspace) -> Option<Result<f64>> {
        let fe = self.elements()?;
        fe.bare_kinetic_energy(omega, ws.fe.as_mut()?)
    }

    /// Convenience: the response at `omega` (allocates a workspace).
    pub fn response(&self, omega: f64) -> Result<Response> {
        let mut ws = self.workspace();
        self.respond(omega, &mut ws)?;
        Ok(ws.response)
    }
}

/// [`Model::respond`] by the finite elements: one profile `L D L^T` at the moduli
/// already in `ws.response` (evaluated once per point), then `T` and the pencil
/// copied into the workspace's (the copy is `O(n)`, under 1% of the point).
fn respond_elements(fe: &crate::fe::FiniteElements, omega: f64, ws: &mut Workspace) -> Result<()> {
    let few = ws.fe.as_mut().expect("an elements model's workspace");
    fe.respond_with_moduli(omega, &ws.response.moduli, few)?;
    fe.pencil_into(omega, few);
    let cols = fe.n_patches() + 1;
    let t = &mut ws.response.transfer;
    for (i, row) in few.transfer().chunks_exact(cols).enumerate() {
        for (c, x) in row.iter().enumerate() {
            t[(i, c)] = *x;
        }
    }
    let p = few.problem();
    ws.problem.dissipation.copy_from(&p.dissipation);
    ws.problem.reference.copy_from(&p.reference);
    ws.problem.omega = omega;
    ws.response.omega = omega;
    Ok(())
}

/// An undamped system is singular at `omega` when `omega^2` is within
/// [`UNDAMPED_RESONANCE_GAP`] (relative) of one of its eigenvalues `lambda`.
pub(crate) fn check_undamped_gap(omega: f64, eigenvalues: &[f64]) -> Result<()> {
    let w2 = omega * omega;
    let gap = eigenvalues
        .iter()
        .map(|l| (w2 / l - 1.0).abs())
        .fold(f64::INFINITY, f64::min);
    if gap < UNDAMPED_RESONANCE_GAP {
        return Err(AcldError::SingularDynamicStiffness {
            freq_hz: omega / (2.0 * PI),
            pivot: gap,
        });
    }
    Ok(())
}

/// Largest system solved by the unblocked in-place elimination when the whole `Z`
/// is factored (the fallback of the patch-first route); above it faer's blocked
/// LU is used. Chosen where the two crossed on the paper-ss model (between 61 and
/// 64 dofs), measured before the vector rewrite and not measured since.
pub const UNBLOCKED_MAX_DOF: usize = 62;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{scenarios, Layout};

    fn model(name: &str, n5: usize, bare: Option<f64>) -> Model {
        let mut s = scenarios::builtin(name).expect("scenario");
        s.discretization.method = crate::layout::Method::Modes;
        s.modes.flexural = n5;
        s.modes.longitudinal = n5;
        if let Some(eta) = bare {
            s = s.bare(eta);
        }
        Model::new(&Layout::new(s).expect("layout")).expect("model")
    }

    fn max_rel(a: &Mat<c64>, b: &Mat<c64>) -> f64 {
        let scale = (0..a.ncols())
            .flat_map(|c| (0..a.nrows()).map(move |i| (i, c)))
            .map(|ij| b[ij].norm())
            .fold(0.0, f64::max);
        (0..a.ncols())
            .flat_map(|c| (0..a.nrows()).map(move |i| (i, c)))
            .map(|ij| (a[ij] - b[ij]).norm() / scale)
            .fold(0.0, f64::max)
    }

    /// The unblocked elimination and faer's blocked LU solve the same system.
    #[test]
    fn unblocked_elimination_matches_blocked_lu() {
        for (name, n5) in [
            ("paper-ss", 12),
            ("paper-cantilever", 8),
            ("paper-clamped", 20),
        ] {
            let m = model(name, n5, None);
            let (mut a, mut b) = (m.workspace(), m.workspace());
            for f in [3.0, 47.0, 212.5, 999.0, 4321.0] {
                let w = 2.0 * PI * f;
                m.assemble(w, &mut a);
                m.solve_lu_with(w, &mut a, true).expect("unblocked");
                m.assemble(w, &mut b);
                m.solve_lu_with(w, &mut b, false).expect("blocked");
                let e = max_rel(&a.response.transfer, &b.response.transfer);
                assert!(e < 1e-11, "{name} N={n5} at {f} Hz: {e:e}");
            }
        }
    }

    fn with_patches(name: &str, n5: usize, patches: &[(f64, f64)]) -> Model {
        let mut s = scenarios::builtin(name).expect("scenario");
        s.discretization.method = crate::layout::Method::Modes;
        s.modes.flexural = n5;
        s.modes.longitudinal = n5;
        s.patches = patches
            .iter()
            .map(|&(a, b)| crate::layout::Patch::paper(a, b))
            .collect();
        Model::new(&Layout::new(s).expect("layout")).expect("model")
    }

    /// The patch-first elimination agrees with the partial-pivoting LU of the whole
    /// `Z` (unblocked and blocked) on 1-8 patches over 1 Hz - 10 kHz, and its
    /// threshold sends hardly any point to the full LU.
    #[test]
    fn patch_first_elimination_matches_full_lu() {
        let layouts: [&[(f64, f64)]; 4] = [
            &[(0.3, 0.6)],
            &[(0.05, 0.25), (0.55, 0.8)],
            &[(0.02, 0.2), (0.25, 0.45), (0.5, 0.7), (0.75, 0.95)],
            &[
                (0.0, 0.1),
                (0.12, 0.22),
                (0.25, 0.35),
                (0.38, 0.48),
                (0.5, 0.6),
                (0.62, 0.72),
                (0.75, 0.85),
                (0.88, 1.0),
            ],
        ];
        let mut refused = Vec::new();
        for name in ["paper-ss", "paper-clamped", "paper-cantilever"] {
            for (l, patches) in layouts.iter().enumerate() {
                let n5 = [12, 10, 8, 6][l];
                let m = with_patches(name, n5, patches);
                let (mut a, mut b, mut c) = (m.workspace(), m.workspace(), m.workspace());
                for j in 0..200 {
                    let f = 10f64.powf(4.0 * j as f64 / 199.0);
                    let w = 2.0 * PI * f;
                    for g in [&mut a, &mut b, &mut c] {
                        for (x, y) in g.response.moduli.iter_mut().zip(m.moduli_at(w)) {
                            *x = y;
                        }
                    }
                    if !m.solve_arrow(w, &mut a).expect("arrow") {
                        // Refused: the full LU answers instead (checked below).
                        refused.push(format!("{name}, {} patches, {f:.0} Hz", patches.len()));
                        m.respond(w, &mut a).expect("full LU");
                    }
                    m.assemble(w, &mut b);
                    m.solve_lu_with(w, &mut b, true).expect("unblocked");
                    m.assemble(w, &mut c);
                    m.solve_lu_with(w, &mut c, false).expect("blocked");
                    for (other, how) in [(&b, "unblocked"), (&c, "blocked")] {
                        let e = max_rel(&a.response.transfer, &other.response.transfer);
                        assert!(
                            e < 1e-10,
                            "{name}, {} patches, {f} Hz: arrow vs {how} LU {e:e}",
                            patches.len()
                        );
                    }
                }
            }
        }
        // Measured: refused once, at 10 kHz on eight short cantilever patches.
        assert!(refused.len() <= 5, "refused at: {refused:?}");
    }

    /// With an elastic core (real `G`), the rigid unknown's diagonal
    /// `G K_G - omega^2 M` vanishes at one frequency although `Z` is regular there:
    /// the patch pivot is refused and the full LU answers, as accurately.
    #[test]
    fn vanishing_patch_pivot_falls_back_to_full_lu() {
        let mut s = scenarios::builtin("paper-ss").expect("scenario");
        s.discretization.method = crate::layout::Method::Modes;
        s.beam.loss_factor = 0.01;
        s.patches[0].viscoelastic.modulus = crate::viscoelastic::ModulusModel::Constant(
            crate::viscoelastic::ConstantModulus::new(1e5, 0.0).expect("modulus"),
        );
        let m = Model::new(&Layout::new(s).expect("layout")).expect("model");
        let c = m.rigid_index(0);
        let w = (1e5 * m.shear()[0][(c, c)] / m.mass()[(c, c)]).sqrt();
        let mut a = m.workspace();
        for (x, y) in a.response.moduli.iter_mut().zip(m.moduli_at(w)) {
            *x = y;
        }
        assert!(!m.solve_arrow(w, &mut a).expect("arrow"), "pivot accepted");
        m.respond(w, &mut a).expect("full LU");
        let mut b = m.workspace();
        b.response.moduli.clone_from(&a.response.moduli);
        m.assemble(w, &mut b);
        m.solve_lu_with(w, &mut b, false).expect("blocked");
        let e = max_rel(&a.response.transfer, &b.response.transfer);
        assert!(e < 1e-10, "fallback vs blocked {e:e}");
    }

    /// A bare beam's modal solution equals the LU solution, damped and undamped.
    #[test]
    fn modal_bare_beam_matches_lu() {
        for name in ["paper-ss", "paper-clamped", "paper-cantilever"] {
            for eta in [1e-3, 0.0] {
                let m = model(name, 16, Some(eta));
                assert!(m.hot.modal.is_some(), "{name}: no modal basis");
                let mut lu = m.clone();
                lu.hot.modal = None;
                let (mut a, mut b) = (m.workspace(), lu.workspace());
                for f in [2.0, 31.0, 250.0, 1700.0] {
                    let w = 2.0 * PI * f;
                    m.respond(w, &mut a).expect("modal");
                    lu.respond(w, &mut b).expect("lu");
                    let e = max_rel(&a.response.transfer, &b.response.transfer);
                    assert!(e < 1e-10, "{name} eta {eta} at {f} Hz: {e:e}");
                    let (ra, rb) = (a.problem.reference[(0, 0)], b.problem.reference[(0, 0)]);
                    assert!(
                        (ra - rb).norm() <= 1e-10 * rb.norm(),
                        "{name}: B {ra} vs {rb}"
                    );
                }
            }
        }
    }

    /// Both paths refuse an undamped bare beam exactly at a natural frequency.
    #[test]
    fn modal_path_reports_undamped_resonance() {
        let m = model("paper-ss", 8, Some(0.0));
        let lambda = m.hot.modal.as_ref().expect("modal").eigenvalues[2];
        let w = lambda.sqrt();
        let mut lu = m.clone();
        lu.hot.modal = None;
        for model in [&m, &lu] {
            let err = model.respond(w, &mut model.workspace()).unwrap_err();
            assert!(
                matches!(err, AcldError::SingularDynamicStiffness { .. }),
                "{err}"
            );
        }
    }
}
