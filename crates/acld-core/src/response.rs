//! The response at one frequency (Eq. 15): one complex LU of the dynamic
//! stiffness, then `Ex` and `Fc`, then the pencil `(A, B)` of the control problem.
//!
//! The caller owns a [`Workspace`] (after faer): [`Model::respond`] writes into it
//! and allocates nothing.

use crate::assembly::Model;
use crate::control::ControlProblem;
use crate::error::{AcldError, Result};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::{Mat, Par};
use num_complex::Complex64 as c64;
use std::f64::consts::PI;

/// Smallest LU pivot, relative to the largest, below which the dynamic stiffness
/// is reported singular rather than solved.
pub const SINGULAR_PIVOT: f64 = 1e-14;

/// For an undamped system (`eta_b = 0`, every `G'' = 0`), the relative distance
/// `|omega^2 / lambda - 1|` to an undamped eigenvalue below which the dynamic
/// stiffness is reported singular. LU pivots do not show this case reliably.
pub const UNDAMPED_RESONANCE_GAP: f64 = 1e-8;

/// Everything that changes with frequency, owned by the caller and reused.
///
/// The dynamic stiffness is assembled row-major with split real and imaginary
/// parts, augmented by the right-hand sides (`[Z | g_1 .. g_n f_ext]`,
/// `n x (n + cols)`), so that each block is one contiguous update; it is then
/// factored in place by faer's partial-pivoting LU.
pub struct Workspace {
    /// Real parts of `[Z | rhs]`, row-major, row stride `n + cols`.
    re: Vec<f64>,
    /// Imaginary parts of `[Z | rhs]`.
    im: Vec<f64>,
    /// `Z`, then its LU factors (faer).
    lu: Mat<c64>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    buf: MemBuffer,
    /// The rows of `T` for one patch's `K_G^k` block, then `K^k T` (compact, `s x cols` each).
    gather: Vec<c64>,
    product: Vec<c64>,
    response: Response,
    problem: ControlProblem,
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
        for (i, qi) in q.iter_mut().enumerate() {
            let mut s = t[(i, n)];
            for (k, vk) in v.iter().enumerate() {
                s += t[(i, k)] * vk;
            }
            *qi = s;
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
    /// The control problem (pencil) of the last response; limits from the layout.
    pub fn problem(&self) -> &ControlProblem {
        &self.problem
    }
    /// Mutable access to the problem, e.g. to set a start or limits.
    pub fn problem_mut(&mut self) -> &mut ControlProblem {
        &mut self.problem
    }
}

impl Model {
    /// A workspace sized for this model.
    pub fn workspace(&self) -> Workspace {
        let n = self.n_dof();
        let cols = self.n_patches() + 1;
        let s = self
            .hot
            .shear_rows
            .first()
            .map_or(self.n_flexural(), |r| r.len())
            .max(self.n_flexural());
        Workspace {
            re: vec![0.0; n * (n + cols)],
            im: vec![0.0; n * (n + cols)],
            lu: Mat::zeros(n, n),
            perm: vec![0; n],
            perm_inv: vec![0; n],
            buf: MemBuffer::new(
                factor::lu_in_place_scratch::<usize, c64>(n, n, Par::Seq, Default::default()).or(
                    solve::solve_in_place_scratch::<usize, c64>(n, cols, Par::Seq),
                ),
            ),
            gather: vec![c64::new(0.0, 0.0); s * cols],
            product: vec![c64::new(0.0, 0.0); s * cols],
            response: Response {
                omega: 0.0,
                moduli: vec![c64::new(0.0, 0.0); cols - 1],
                transfer: Mat::zeros(n, cols),
            },
            problem: ControlProblem {
                omega: 0.0,
                dissipation: Mat::zeros(cols, cols),
                reference: Mat::zeros(cols, cols),
                max_voltage: self.layout().max_voltages(),
                start: None,
            },
        }
    }

    /// Solves the dynamics at `omega` (rad/s): the scaled sum, one LU, `Ex` and `Fc`
    /// (Eq. 15), then the pencil `A = T^H (sum_k pi G_k'' K_G^k) T`,
    /// `B = T^H (K_b / 2) T` (Eqs. 19, 21). Writes into `ws`; allocates nothing.
    pub fn respond(&self, omega: f64, ws: &mut Workspace) -> Result<()> {
        crate::layout::check_frequency("frequency", omega / (2.0 * PI))?;
        let n = self.n_dof();
        let n5 = self.n_flexural();
        let np = self.n_patches();
        let cols = np + 1;
        let width = n + cols;
        let eta_b = self.host_loss_factor();
        let w2 = omega * omega;
        for (g, m) in ws.response.moduli.iter_mut().zip(self.moduli_at(omega)) {
            *g = m;
        }
        let hot = &self.hot;
        // [Z | rhs] with Z = K_e - w^2 M + j eta_b K_b + sum_k G_k K_G^k, block by block.
        for i in 0..n {
            let (zr, zi) = (
                &mut ws.re[i * width..(i + 1) * width],
                &mut ws.im[i * width..(i + 1) * width],
            );
            let (ke, m) = (
                &hot.stiffness[i * n..(i + 1) * n],
                &hot.mass[i * n..(i + 1) * n],
            );
            for j in 0..n {
                zr[j] = ke[j] - w2 * m[j];
            }
            zi[..n].fill(0.0);
            for k in 0..np {
                zr[n + k] = self.control[k][i];
                zi[n + k] = 0.0;
            }
            zr[n + np] = self.load[i].re;
            zi[n + np] = self.load[i].im;
        }
        if eta_b != 0.0 {
            for i in 0..n5 {
                let zi = &mut ws.im[i * width..i * width + n5];
                for (z, kb) in zi.iter_mut().zip(&hot.bending[i * n5..(i + 1) * n5]) {
                    *z += eta_b * kb;
                }
            }
        }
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
                add_scaled(&mut zr[..n5], &mut zi[..n5], kw, *g);
                add_scaled(
                    &mut zr[off..off + kp.len()],
                    &mut zi[off..off + kp.len()],
                    kp,
                    *g,
                );
            }
        }

        let t = &mut ws.response.transfer;
        for i in 0..n {
            let (zr, zi) = (
                &ws.re[i * width..(i + 1) * width],
                &ws.im[i * width..(i + 1) * width],
            );
            for j in 0..n {
                ws.lu[(i, j)] = c64::new(zr[j], zi[j]);
            }
            for c in 0..cols {
                t[(i, c)] = c64::new(zr[n + c], zi[n + c]);
            }
        }
        let stack = MemStack::new(&mut ws.buf);
        let (_, perm) = factor::lu_in_place(
            ws.lu.as_mut(),
            &mut ws.perm,
            &mut ws.perm_inv,
            Par::Seq,
            stack,
            Default::default(),
        );
        // Smallest pivot relative to the largest; a NaN pivot counts as singular.
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        for i in 0..n {
            let p = ws.lu[(i, i)].norm();
            if !p.is_finite() {
                lo = f64::NAN;
                break;
            }
            lo = lo.min(p);
            hi = hi.max(p);
        }
        if lo.is_nan() || lo <= SINGULAR_PIVOT * hi {
            return Err(AcldError::SingularDynamicStiffness {
                freq_hz: omega / (2.0 * PI),
                pivot: lo / hi,
            });
        }
        if eta_b == 0.0 && ws.response.moduli.iter().all(|g| g.im == 0.0) {
            // Undamped: Z = K(omega) - omega^2 M is real symmetric and singular exactly on
            // its eigenvalues (rare input; the eigen-decomposition allocates).
            let (vals, _) = self.undamped_eigen(omega)?;
            let gap = vals
                .iter()
                .map(|l| (w2 / l - 1.0).abs())
                .fold(f64::INFINITY, f64::min);
            if gap < UNDAMPED_RESONANCE_GAP {
                return Err(AcldError::SingularDynamicStiffness {
                    freq_hz: omega / (2.0 * PI),
                    pivot: gap,
                });
            }
        }
        solve::solve_in_place(
            ws.lu.as_ref(),
            ws.lu.as_ref(),
            perm,
            t.as_mut(),
            Par::Seq,
            stack,
        );
        ws.response.omega = omega;

        // A = sum_k pi G_k'' T_k^H K^k T_k and B = T_W^H (K_b / 2) T_W on the compact blocks.
        ws.problem.dissipation.fill(c64::new(0.0, 0.0));
        for ((kg, rows), g) in hot
            .shear
            .iter()
            .zip(&hot.shear_rows)
            .zip(&ws.response.moduli)
        {
            add_form(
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
        debug_assert_eq!(ws.problem.dissipation.nrows(), cols);
        ws.problem.omega = omega;
        Ok(())
    }

    /// Convenience: the control problem at `omega` (allocates a workspace).
    pub fn control_problem(&self, omega: f64) -> Result<ControlProblem> {
        let mut ws = self.workspace();
        self.respond(omega, &mut ws)?;
        Ok(ws.problem)
    }

    /// Convenience: the response at `omega` (allocates a workspace).
    pub fn response(&self, omega: f64) -> Result<Response> {
        let mut ws = self.workspace();
        self.respond(omega, &mut ws)?;
        Ok(ws.response)
    }
}

/// `out += s T_R^H K T_R`, `K` real symmetric `m x m` row-major on the rows `rows` of `T`
/// (upper triangle of `out` only; see [`hermitian`]).
#[allow(clippy::too_many_arguments)]
fn add_form(
    out: &mut Mat<c64>,
    k: &[f64],
    rows: impl Iterator<Item = usize>,
    m: usize,
    t: &Mat<c64>,
    s: f64,
    gather: &mut [c64],
    product: &mut [c64],
) {
    if s == 0.0 || m == 0 {
        return;
    }
    let cols = t.ncols();
    // gather: column-major m x cols copy of T's rows.
    for (a, i) in rows.enumerate() {
        for c in 0..cols {
            gather[c * m + a] = t[(i, c)];
        }
    }
    // product = K gather (K symmetric: row a of K times column c).
    for c in 0..cols {
        let tc = &gather[c * m..(c + 1) * m];
        for a in 0..m {
            let krow = &k[a * m..(a + 1) * m];
            product[c * m + a] = dot_real(krow, tc);
        }
    }
    for a in 0..cols {
        let ta = &gather[a * m..(a + 1) * m];
        for b in a..cols {
            let pb = &product[b * m..(b + 1) * m];
            let mut acc = c64::new(0.0, 0.0);
            for (x, y) in ta.iter().zip(pb) {
                acc += x.conj() * y;
            }
            out[(a, b)] += acc * s;
        }
    }
}

/// `(zr, zi) += g k` for real `k`.
#[inline]
fn add_scaled(zr: &mut [f64], zi: &mut [f64], k: &[f64], g: c64) {
    for ((r, i), v) in zr.iter_mut().zip(zi.iter_mut()).zip(k) {
        *r += g.re * v;
        *i += g.im * v;
    }
}

/// `sum_j k_j z_j` for real `k`.
#[inline]
fn dot_real(k: &[f64], z: &[c64]) -> c64 {
    let (mut r0, mut i0, mut r1, mut i1) = (0.0, 0.0, 0.0, 0.0);
    let mut kc = k.chunks_exact(2);
    let mut zc = z.chunks_exact(2);
    for (kk, zz) in (&mut kc).zip(&mut zc) {
        r0 += kk[0] * zz[0].re;
        i0 += kk[0] * zz[0].im;
        r1 += kk[1] * zz[1].re;
        i1 += kk[1] * zz[1].im;
    }
    for (kk, zz) in kc.remainder().iter().zip(zc.remainder()) {
        r0 += kk * zz.re;
        i0 += kk * zz.im;
    }
    c64::new(r0 + r1, i0 + i1)
}

/// Makes `out` exactly Hermitian from its upper triangle.
fn hermitian(out: &mut Mat<c64>) {
    let cols = out.nrows();
    for a in 0..cols {
        out[(a, a)].im = 0.0;
        for b in 0..a {
            out[(a, b)] = out[(b, a)].conj();
        }
    }
}
