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

/// Everything that changes with frequency, owned by the caller and reused.
pub struct Workspace {
    lu: Mat<c64>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    buf: MemBuffer,
    scratch: Mat<c64>,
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
        let req = factor::lu_in_place_scratch::<usize, c64>(n, n, Par::Seq, Default::default()).or(
            solve::solve_in_place_scratch::<usize, c64>(n, cols, Par::Seq),
        );
        Workspace {
            lu: Mat::zeros(n, n),
            perm: vec![0; n],
            perm_inv: vec![0; n],
            buf: MemBuffer::new(req),
            scratch: Mat::zeros(n, cols),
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
        if !(omega.is_finite() && omega > 0.0) {
            return Err(crate::error::invalid(
                "frequency",
                omega / (2.0 * PI),
                "a finite frequency > 0 Hz",
            ));
        }
        let n = self.n_dof();
        let np = self.n_patches();
        let eta_b = self.host_loss_factor();
        let w2 = omega * omega;
        for (g, m) in ws.response.moduli.iter_mut().zip(self.moduli_at(omega)) {
            *g = m;
        }
        let (m, ke, kb) = (&self.mass, &self.stiffness, &self.bending);
        for j in 0..n {
            for i in 0..n {
                ws.lu[(i, j)] = c64::new(ke[(i, j)] - w2 * m[(i, j)], eta_b * kb[(i, j)]);
            }
        }
        for (kg, g) in self.shear.iter().zip(&ws.response.moduli) {
            for j in 0..n {
                for i in 0..n {
                    let v = kg[(i, j)];
                    if v != 0.0 {
                        ws.lu[(i, j)] += g * v;
                    }
                }
            }
        }
        let t = &mut ws.response.transfer;
        for k in 0..np {
            for i in 0..n {
                t[(i, k)] = c64::new(self.control[k][i], 0.0);
            }
        }
        for i in 0..n {
            t[(i, np)] = self.load[i];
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
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        for i in 0..n {
            let p = ws.lu[(i, i)].norm();
            lo = lo.min(p);
            hi = hi.max(p);
        }
        if lo.is_nan() || lo <= SINGULAR_PIVOT * hi {
            return Err(AcldError::SingularDynamicStiffness {
                freq_hz: omega / (2.0 * PI),
                pivot: lo / hi,
            });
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

        // A and B: scratch = (sum_k pi G_k'' K_G^k) T, then T^H scratch; likewise K_b / 2.
        let cols = np + 1;
        ws.scratch.fill(c64::new(0.0, 0.0));
        for (kg, g) in self.shear.iter().zip(&ws.response.moduli) {
            accumulate(&mut ws.scratch, kg, t, PI * g.im);
        }
        gram(&mut ws.problem.dissipation, t, &ws.scratch);
        ws.scratch.fill(c64::new(0.0, 0.0));
        accumulate(&mut ws.scratch, kb, t, 0.5);
        gram(&mut ws.problem.reference, t, &ws.scratch);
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

/// `out += s K T` for real symmetric `K`, skipping its zero rows.
fn accumulate(out: &mut Mat<c64>, k: &Mat<f64>, t: &Mat<c64>, s: f64) {
    let n = k.nrows();
    for c in 0..t.ncols() {
        for j in 0..n {
            let tj = t[(j, c)] * s;
            if tj == c64::new(0.0, 0.0) {
                continue;
            }
            for i in 0..n {
                let v = k[(i, j)];
                if v != 0.0 {
                    out[(i, c)] += tj * v;
                }
            }
        }
    }
}

/// `out = T^H S`, made exactly Hermitian.
fn gram(out: &mut Mat<c64>, t: &Mat<c64>, s: &Mat<c64>) {
    let (n, cols) = (t.nrows(), t.ncols());
    for a in 0..cols {
        for b in a..cols {
            let mut acc = c64::new(0.0, 0.0);
            for i in 0..n {
                acc += t[(i, a)].conj() * s[(i, b)];
            }
            out[(a, b)] = acc;
        }
    }
    for a in 0..cols {
        out[(a, a)].im = 0.0;
        for b in 0..a {
            out[(a, b)] = out[(b, a)].conj();
        }
    }
}
