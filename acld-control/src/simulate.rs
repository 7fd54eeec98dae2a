//! The time response of the closed loop to an impulse, a step or a tone burst of the
//! scenario's load, with the amplifiers' limit `|V_k| <= V_max` as saturation.
//!
//! Integrator: exact discretization. The state `Z = [X; e; v]` holds the plant and the
//! loops' states `X`, the load's generator `e` (`f(t) = B_re e_0 + B_im e_1`: constant for
//! a step, the oscillator `e = [sin w t, cos w t]` for a burst) and the held voltages `v`
//! of saturated patches, so that `Z' = F Z` on each step and `Z(t + h) = exp(F h) Z(t)`
//! is exact: no step-size error for the linear part, at any stiffness (the piezo's axial
//! poles near 1e6 rad/s and the GHM's relaxations need no small step). Saturation is
//! decided at each step's start: a patch whose feedback voltage exceeds `V_max` is
//! held at `+-V_max` for the step, the others stay in the loop (one `F` per pattern,
//! cached). The energy flows over a step are exact too,
//! `int_0^h Z^T Q Z dt = Z(t)^T [int_0^h exp(F t)^T Q exp(F t) dt] Z(t)`, for the core's
//! dissipation, the actuators' and the load's work; `|x|^2 / 2` is the stored energy,
//! so `load work + actuator work = dissipated + stored` holds to rounding.
//!
//! With no voltage limit, a stable loop with a well-conditioned eigenbasis is not
//! stepped this way but propagated in its real block-diagonal eigenbasis
//! ([`crate::simulate_modal`]: `O(nx)` a step, the outputs and energies of a block of
//! samples by matrix products, the works by block Lyapunov solutions);
//! [`simulate_stepped`] keeps this stepping for any loop, and the tests compare the two.

use crate::analysis::ClosedLoop;
use crate::error::{ControlError, Result};
use crate::feedback::loop_system;
use crate::matrix_exp::propagators;
use crate::realization::Coordinate;
use faer::Mat;
use std::collections::HashMap;
use std::f64::consts::PI;

/// The time function of the load (times the scenario's pressure and point forces).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Input {
    /// `f(t) = F delta(t)`: an impulse of 1 s times the load's amplitude.
    Impulse,
    /// `f(t) = F` from `t = 0`.
    Step,
    /// `f(t) = F sin(2 pi f t)` for `0 <= t <= cycles / f`, then 0.
    Burst {
        /// Frequency (Hz).
        freq_hz: f64,
        /// Number of cycles (> 0, need not be whole).
        cycles: f64,
    },
}

/// What to simulate.
#[derive(Clone, Debug, PartialEq)]
pub struct SimulateOptions {
    /// The load's time function.
    pub input: Input,
    /// Simulated time (s): samples at `0, h, 2h, ...` up to the first `n h >= duration`.
    pub duration_s: f64,
    /// The step `h` (s): the output sampling and where saturation is decided.
    pub step_s: f64,
    /// The amplifiers' limits `|V_k| <= max_voltage[k]` (V): empty for none, one entry
    /// for every patch, or one per patch (`f64::INFINITY` for a patch without one).
    pub max_voltage: Vec<f64>,
}

/// Most samples of one response.
pub const MAX_SAMPLES: usize = 2_000_000;

impl SimulateOptions {
    /// The default step: 20 kHz sampling, finer for a burst (40 samples a period).
    pub fn default_step(input: &Input) -> f64 {
        match input {
            Input::Burst { freq_hz, .. } => (1.0 / (40.0 * freq_hz)).min(5e-5),
            _ => 5e-5,
        }
    }
}

/// The sampled response; every vector has one entry per sample.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TimeResponse {
    /// Time (s).
    pub time_s: Vec<f64>,
    /// The load's time function at the sample (0 for an impulse).
    pub load_factor: Vec<f64>,
    /// Each patch loop's sensor output `y_k` (its unit: m for `w` or the extension, rad for the slope).
    pub sensor: Vec<Vec<f64>>,
    /// Each patch's voltage (V), as applied from the sample on.
    pub voltage: Vec<Vec<f64>>,
    /// Kinetic energy of the beam's amplitudes `q' M q' / 2` (J).
    pub kinetic_energy_j: Vec<f64>,
    /// Stored energy, kinetic plus strain, with the GHM's internal ones (J).
    pub stored_energy_j: Vec<f64>,
    /// Work done by the load since `t = 0` (J).
    pub load_work_j: Vec<f64>,
    /// Work done by the actuators on the beam since `t = 0` (J; negative when they damp).
    pub actuator_work_j: Vec<f64>,
    /// Energy dissipated in the core since `t = 0` (J).
    pub dissipated_j: Vec<f64>,
    /// Steps with at least one patch saturated.
    pub saturated_steps: usize,
    /// The state dimension integrated.
    pub n_states: usize,
    /// Propagated in the closed loop's real eigenbasis (no limit, a stable loop with a
    /// well-conditioned basis); `false`: stepped by `exp(F h)`.
    pub eigenbasis: bool,
}

impl TimeResponse {
    /// `load work + actuator work - dissipated - stored` (J) at each sample.
    pub fn balance_j(&self, i: usize) -> f64 {
        self.load_work_j[i] + self.actuator_work_j[i]
            - self.dissipated_j[i]
            - self.stored_energy_j[i]
    }
}

fn invalid(field: &str, value: impl ToString, allowed: &str) -> ControlError {
    ControlError::Invalid {
        field: field.into(),
        value: value.to_string(),
        allowed: allowed.into(),
    }
}

/// Checks the options; returns the number of steps.
fn check(o: &SimulateOptions) -> Result<usize> {
    if !(o.duration_s.is_finite() && o.duration_s > 0.0 && o.duration_s <= 1e4) {
        return Err(invalid(
            "--duration",
            o.duration_s,
            "a time > 0, at most 1e4 s",
        ));
    }
    if !(o.step_s.is_finite() && o.step_s > 0.0 && o.step_s <= o.duration_s) {
        return Err(invalid(
            "--step",
            o.step_s,
            "a time > 0, at most the duration",
        ));
    }
    let n = (o.duration_s / o.step_s * (1.0 - 1e-12)).ceil();
    if n >= MAX_SAMPLES as f64 {
        return Err(invalid(
            "--step",
            o.step_s,
            &format!("a step giving fewer than {MAX_SAMPLES} samples over the duration"),
        ));
    }
    for &v in &o.max_voltage {
        if v.is_nan() || v < 0.0 {
            return Err(invalid("--max-voltage", v, "a voltage >= 0"));
        }
    }
    if let Input::Burst { freq_hz, cycles } = o.input {
        let (lo, hi) = acld_core::layout::FREQUENCY;
        if !(freq_hz.is_finite() && freq_hz >= lo && freq_hz <= hi) {
            return Err(invalid(
                "--input burst:F",
                freq_hz,
                &format!("a frequency from {lo:e} to {hi:e} Hz"),
            ));
        }
        if !(cycles.is_finite() && cycles > 0.0 && cycles <= 1e7) {
            return Err(invalid(
                "--input burst:F,CYCLES",
                cycles,
                "a number of cycles > 0, at most 1e7",
            ));
        }
    }
    Ok(n.max(1.0) as usize)
}

/// One saturation pattern's step, as the per-step kernel reads it. `Z = [X; e; v]`
/// with `X` the `nx` dynamic states and the tail `e` (the load's generator) and `v`
/// (the held voltages): `e` and `v` evolve by themselves (a rotation, a constant), so
/// only `X` needs `Phi`'s rows, and each energy form `Z^T M Z` splits into its
/// `X`-`X` block, stored as a packed upper triangle (off-diagonal entries doubled,
/// `None` where the block is exactly zero: the load's work always, the actuators'
/// when every patch is held) and its tail rows. Per step `2 nx^2` multiply-adds
/// instead of the `4 nz^2` of the stacked dense product, as dot products of four
/// rows at a time (eight independent sums in registers; no store per multiply-add).
struct Step {
    nx: usize,
    nz: usize,
    /// `Phi`'s first `nx` rows in panels of four rows (row-major `4 x nz` each, the
    /// last padded with zero rows).
    phi: Vec<f64>,
    /// `Phi`'s generator block `[[p00, p01], [p10, p11]]` (rows and columns `nx, nx + 1`).
    rot: [f64; 4],
    /// The dissipation, actuator-work and load-work forms.
    forms: [Form; 3],
    /// The stacked dense `[Phi; M_D; M_V; M_F]` (column-major), for the reference stepping.
    #[cfg(test)]
    dense: Vec<f64>,
}

/// `Z^T M Z` of a symmetric `M` (see [`Step`]).
struct Form {
    /// The `X`-`X` block's upper triangle (off-diagonal entries doubled) in panels of
    /// four rows: panel `b` holds rows `4b..4b + 4`, columns `4b..nx` (row-major,
    /// zero left of the diagonal and on padding rows).
    packed: Option<Vec<f64>>,
    /// The tail rows `M[nx + t, 0..nz]`, row after row.
    tail: Vec<f64>,
}

impl Form {
    fn new(m: &Mat<f64>, nx: usize) -> Form {
        let nz = m.nrows();
        let zero = (0..nx).all(|j| (0..nx).all(|i| m[(i, j)] == 0.0));
        let packed = (!zero).then(|| {
            let mut p = Vec::with_capacity(nx * (nx + 7) / 2);
            for c0 in (0..nx).step_by(4) {
                for i in c0..c0 + 4 {
                    p.extend((c0..nx).map(|j| match () {
                        _ if i >= nx || j < i => 0.0,
                        _ if i == j => m[(i, j)],
                        _ => 2.0 * m[(i, j)],
                    }));
                }
            }
            p
        });
        let mut tail = Vec::with_capacity((nz - nx) * nz);
        for a in nx..nz {
            tail.extend((0..nz).map(|b| m[(a, b)]));
        }
        Form { packed, tail }
    }

    /// The tail's share `2 z_t^T M_tx z_x + z_t^T M_tt z_t`.
    fn tail_part(&self, nx: usize, z: &[f64]) -> f64 {
        let nz = z.len();
        let mut s = 0.0;
        for (t, row) in self.tail.chunks_exact(nz).enumerate() {
            let zt = z[nx + t];
            if zt == 0.0 {
                continue;
            }
            let x: f64 = row[..nx].iter().zip(&z[..nx]).map(|(a, b)| a * b).sum();
            let tt: f64 = row[nx..].iter().zip(&z[nx..]).map(|(a, b)| a * b).sum();
            s += zt * (2.0 * x + tt);
        }
        s
    }
}

/// The system in the form the steps need.
struct Plan {
    sys: crate::feedback::LoopSystem,
    nx: usize,
    nz: usize,
    omega: f64,
    b_re: Vec<f64>,
    b_im: Vec<f64>,
    q_d: Mat<f64>,
    q_f: Mat<f64>,
}

impl Plan {
    /// `F` and `Q_V` of a pattern (0 free, +-1 held at +-V_max).
    fn matrices(&self, pattern: &[i8]) -> (Mat<f64>, Mat<f64>) {
        let (nx, nz) = (self.nx, self.nz);
        let ns = self.sys.n_plant;
        let mut f = Mat::<f64>::zeros(nz, nz);
        for j in 0..nx {
            for i in 0..nx {
                f[(i, j)] = self.sys.a[(i, j)];
            }
        }
        let mut qv = Mat::<f64>::zeros(nz, nz);
        for (k, &p) in pattern.iter().enumerate() {
            // V_k as a row on Z.
            let mut row = vec![0.0; nz];
            if p == 0 {
                for (j, r) in row.iter_mut().enumerate().take(nx) {
                    *r = -self.sys.k[(k, j)];
                }
            } else {
                row[nx + 2 + k] = 1.0;
            }
            for (j, &r) in row.iter().enumerate() {
                if r != 0.0 {
                    for i in 0..nx {
                        f[(i, j)] += self.sys.b_v[(i, k)] * r;
                    }
                }
            }
            for i in 0..ns {
                let b = self.sys.b_v[(i, k)];
                if b != 0.0 {
                    for (j, &r) in row.iter().enumerate() {
                        qv[(i, j)] += 0.5 * b * r;
                        qv[(j, i)] += 0.5 * b * r;
                    }
                }
            }
        }
        for i in 0..ns {
            f[(i, nx)] = self.b_re[i];
            f[(i, nx + 1)] = self.b_im[i];
        }
        f[(nx, nx + 1)] = self.omega;
        f[(nx + 1, nx)] = -self.omega;
        (f, qv)
    }

    fn step(&self, pattern: &[i8], h: f64) -> Step {
        let (f, qv) = self.matrices(pattern);
        let (phi, ms) = propagators(&f, &[&self.q_d, &qv, &self.q_f], h, self.nx);
        let (nx, nz) = (self.nx, self.nz);
        let mut p = Vec::with_capacity(nx.next_multiple_of(4) * nz);
        for i in 0..nx.next_multiple_of(4) {
            p.extend((0..nz).map(|j| if i < nx { phi[(i, j)] } else { 0.0 }));
        }
        Step {
            nx,
            nz,
            phi: p,
            rot: [
                phi[(nx, nx)],
                phi[(nx, nx + 1)],
                phi[(nx + 1, nx)],
                phi[(nx + 1, nx + 1)],
            ],
            forms: [
                Form::new(&ms[0], nx),
                Form::new(&ms[1], nx),
                Form::new(&ms[2], nx),
            ],
            #[cfg(test)]
            dense: {
                let rows = 4 * nz;
                let mut s = vec![0.0; rows * nz];
                for j in 0..nz {
                    for i in 0..nz {
                        s[j * rows + i] = phi[(i, j)];
                        for (b, m) in ms.iter().enumerate() {
                            s[j * rows + (b + 1) * nz + i] = m[(i, j)];
                        }
                    }
                }
                s
            },
        }
    }
}

/// The per-step buffer: `Phi z` (and the reference stepping's stacked product).
struct Scratch {
    y: Vec<f64>,
    /// The vector kernel the CPU runs (checked once).
    simd: Simd,
}

/// Which kernel: portable, AVX2 with FMA, or AVX-512.
#[derive(Clone, Copy, PartialEq)]
enum Simd {
    None,
    #[cfg(target_arch = "x86_64")]
    Avx2,
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl Scratch {
    fn new(nz: usize) -> Scratch {
        #[cfg(target_arch = "x86_64")]
        let simd = if std::is_x86_feature_detected!("avx512f") {
            Simd::Avx512
        } else if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            Simd::Avx2
        } else {
            Simd::None
        };
        #[cfg(not(target_arch = "x86_64"))]
        let simd = Simd::None;
        Scratch {
            y: vec![0.0; 4 * nz],
            simd,
        }
    }
}

/// The dot products of four rows (row-major `4 x x.len()` in `rows`) with `x`, each in
/// order (the portable path).
#[inline(always)]
fn dot4(rows: &[f64], x: &[f64]) -> [f64; 4] {
    let n = x.len();
    let mut d = [0.0; 4];
    for (r, out) in d.iter_mut().enumerate() {
        *out = rows[r * n..(r + 1) * n]
            .iter()
            .zip(x)
            .map(|(a, b)| a * b)
            .sum();
    }
    d
}

/// [`dot4`] with AVX2 and fused multiply-adds: two partial sums per row (eight
/// independent chains, enough to hide the multiply-add latency), `x` loaded once for
/// the four rows.
///
/// # Safety
/// The CPU must have AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn dot4_avx2(rows: &[f64], x: &[f64]) -> [f64; 4] {
    use std::arch::x86_64::*;
    let n = x.len();
    assert!(rows.len() >= 4 * n);
    let (pr, px) = (rows.as_ptr(), x.as_ptr());
    let mut acc = [_mm256_setzero_pd(); 8];
    let mut c = 0;
    // SAFETY: every load reads entries c..c+4 <= n of x and of a row (assert above).
    unsafe {
        while c + 8 <= n {
            let x0 = _mm256_loadu_pd(px.add(c));
            let x1 = _mm256_loadu_pd(px.add(c + 4));
            for r in 0..4 {
                let p = pr.add(r * n + c);
                acc[2 * r] = _mm256_fmadd_pd(_mm256_loadu_pd(p), x0, acc[2 * r]);
                acc[2 * r + 1] = _mm256_fmadd_pd(_mm256_loadu_pd(p.add(4)), x1, acc[2 * r + 1]);
            }
            c += 8;
        }
        if c + 4 <= n {
            let x0 = _mm256_loadu_pd(px.add(c));
            for r in 0..4 {
                acc[2 * r] = _mm256_fmadd_pd(_mm256_loadu_pd(pr.add(r * n + c)), x0, acc[2 * r]);
            }
            c += 4;
        }
    }
    let mut d = [0.0; 4];
    for (r, out) in d.iter_mut().enumerate() {
        let mut l = [0.0f64; 4];
        // SAFETY: `l` holds four f64.
        unsafe { _mm256_storeu_pd(l.as_mut_ptr(), _mm256_add_pd(acc[2 * r], acc[2 * r + 1])) };
        let mut t = (l[0] + l[2]) + (l[1] + l[3]);
        for j in c..n {
            t = rows[r * n + j].mul_add(x[j], t);
        }
        *out = t;
    }
    d
}

/// [`dot4_avx2`] with AVX-512: eight columns a register.
///
/// # Safety
/// The CPU must have AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn dot4_avx512(rows: &[f64], x: &[f64]) -> [f64; 4] {
    use std::arch::x86_64::*;
    let n = x.len();
    assert!(rows.len() >= 4 * n);
    let (pr, px) = (rows.as_ptr(), x.as_ptr());
    let mut acc = [_mm512_setzero_pd(); 8];
    let mut c = 0;
    // SAFETY: every load reads entries c..c+8 <= n of x and of a row (assert above).
    unsafe {
        while c + 16 <= n {
            let x0 = _mm512_loadu_pd(px.add(c));
            let x1 = _mm512_loadu_pd(px.add(c + 8));
            for r in 0..4 {
                let p = pr.add(r * n + c);
                acc[2 * r] = _mm512_fmadd_pd(_mm512_loadu_pd(p), x0, acc[2 * r]);
                acc[2 * r + 1] = _mm512_fmadd_pd(_mm512_loadu_pd(p.add(8)), x1, acc[2 * r + 1]);
            }
            c += 16;
        }
        if c + 8 <= n {
            let x0 = _mm512_loadu_pd(px.add(c));
            for r in 0..4 {
                acc[2 * r] = _mm512_fmadd_pd(_mm512_loadu_pd(pr.add(r * n + c)), x0, acc[2 * r]);
            }
            c += 8;
        }
    }
    let mut d = [0.0; 4];
    for (r, out) in d.iter_mut().enumerate() {
        let mut t = _mm512_reduce_add_pd(_mm512_add_pd(acc[2 * r], acc[2 * r + 1]));
        for j in c..n {
            t = rows[r * n + j].mul_add(x[j], t);
        }
        *out = t;
    }
    d
}

/// `z_x^T U z_x` of a packed upper triangle in panels (see [`Form::packed`]).
#[inline(always)]
fn packed_form(p: &[f64], nx: usize, z: &[f64], dot4: impl Fn(&[f64], &[f64]) -> [f64; 4]) -> f64 {
    let mut v = 0.0;
    let mut off = 0;
    for c0 in (0..nx).step_by(4) {
        let len = nx - c0;
        let d = dot4(&p[off..off + 4 * len], &z[c0..nx]);
        for (r, dr) in d.iter().enumerate().take(nx - c0) {
            v += z[c0 + r] * dr;
        }
        off += 4 * len;
    }
    v
}

/// `y = Phi_x z` and the three forms' `X`-`X` parts.
#[inline(always)]
fn kernel(
    st: &Step,
    z: &[f64],
    y: &mut [f64],
    dot4: impl Fn(&[f64], &[f64]) -> [f64; 4] + Copy,
) -> [f64; 3] {
    let (nx, nz) = (st.nx, st.nz);
    for (b, panel) in st.phi.chunks_exact(4 * nz).enumerate() {
        let d = dot4(panel, z);
        for (r, dr) in d.iter().enumerate().take(nx - 4 * b) {
            y[4 * b + r] = *dr;
        }
    }
    let mut out = [0.0; 3];
    for (o, form) in out.iter_mut().zip(&st.forms) {
        if let Some(p) = &form.packed {
            *o = packed_form(p, nx, z, dot4);
        }
    }
    out
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn kernel_avx2(st: &Step, z: &[f64], y: &mut [f64]) -> [f64; 3] {
    // SAFETY: this function runs only where AVX2 and FMA are enabled.
    kernel(st, z, y, |a, b| unsafe { dot4_avx2(a, b) })
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn kernel_avx512(st: &Step, z: &[f64], y: &mut [f64]) -> [f64; 3] {
    // SAFETY: this function runs only where AVX-512F is enabled.
    kernel(st, z, y, |a, b| unsafe { dot4_avx512(a, b) })
}

/// Applies a step: `z <- Phi z`, returns `(dissipated, actuator work, load work)` over it.
fn apply(st: &Step, z: &mut [f64], s: &mut Scratch) -> (f64, f64, f64) {
    let (nx, nz) = (st.nx, st.nz);
    debug_assert_eq!(z.len(), nz);
    #[cfg(target_arch = "x86_64")]
    let xx = match s.simd {
        // SAFETY: AVX-512F was detected at run time (Scratch::new).
        Simd::Avx512 => unsafe { kernel_avx512(st, z, &mut s.y) },
        // SAFETY: AVX2 and FMA were detected at run time (Scratch::new).
        Simd::Avx2 => unsafe { kernel_avx2(st, z, &mut s.y) },
        Simd::None => kernel(st, z, &mut s.y, dot4),
    };
    #[cfg(not(target_arch = "x86_64"))]
    let xx = kernel(st, z, &mut s.y, dot4);
    let mut flows = [0.0; 3];
    for ((out, form), x) in flows.iter_mut().zip(&st.forms).zip(xx) {
        *out = x + form.tail_part(nx, z);
    }
    z[..nx].copy_from_slice(&s.y[..nx]);
    let (e0, e1) = (z[nx], z[nx + 1]);
    z[nx] = st.rot[0] * e0 + st.rot[1] * e1;
    z[nx + 1] = st.rot[2] * e0 + st.rot[3] * e1;
    (flows[0], flows[1], flows[2])
}

/// The reference stepping: the stacked dense product of the earlier implementation.
#[cfg(test)]
fn apply_dense(st: &Step, z: &mut [f64], y: &mut [f64]) -> (f64, f64, f64) {
    let nz = z.len();
    let rows = 4 * nz;
    y.iter_mut().for_each(|v| *v = 0.0);
    for (j, &zj) in z.iter().enumerate() {
        if zj != 0.0 {
            let col = &st.dense[j * rows..(j + 1) * rows];
            for (yi, ci) in y.iter_mut().zip(col) {
                *yi += ci * zj;
            }
        }
    }
    let dot = |b: usize| -> f64 {
        y[b * nz..(b + 1) * nz]
            .iter()
            .zip(z.iter())
            .map(|(a, b)| a * b)
            .sum()
    };
    let flows = (dot(1), dot(2), dot(3));
    z.copy_from_slice(&y[..nz]);
    flows
}

/// Simulates the closed loop `cl` (its realization: the GHM core), a sample at every
/// step: in the eigenbasis where it applies (no limit), otherwise by stepping, about
/// `2 nz^2` multiply-adds a step (`Phi`'s rows and the two energy forms).
pub fn simulate(cl: &ClosedLoop, o: &SimulateOptions) -> Result<TimeResponse> {
    run(cl, o, false, 1, true)
}

/// [`simulate`] with a sample every `every` steps (and at the last), for an output rate
/// below the step's: the samples are those of [`simulate`] at the same times, the work
/// and dissipation over each interval exact. Where no patch has a voltage limit (no
/// saturation to decide at each step) an interval is one exact step of `every h`
/// (`exp(F every h)` and its energy integrals, made once), so the cost is about
/// `2 nz^2` a sample and nothing between; with a limit, and over the interval where a
/// burst ends, it is stepped at `h` (the saturation is decided at every step).
pub fn simulate_sampled(
    cl: &ClosedLoop,
    o: &SimulateOptions,
    every: usize,
) -> Result<TimeResponse> {
    if every == 0 {
        return Err(invalid("output interval", 0, "at least one step"));
    }
    run(cl, o, false, every, true)
}

/// [`simulate_sampled`] by stepping `exp(F h)` (and `exp(F every h)`) with the exact
/// step integrals, never in the eigenbasis: the path a voltage limit takes, and the
/// reference the eigenbasis path is tested against.
pub fn simulate_stepped(
    cl: &ClosedLoop,
    o: &SimulateOptions,
    every: usize,
) -> Result<TimeResponse> {
    if every == 0 {
        return Err(invalid("output interval", 0, "at least one step"));
    }
    run(cl, o, false, every, false)
}

/// [`simulate`], with the reference (stacked dense) stepping when `dense`, a sample
/// every `every` steps; in the closed loop's eigenbasis when `modal` and no patch has
/// a limit (if the basis is usable: [`crate::simulate_modal`]).
fn run(
    cl: &ClosedLoop,
    o: &SimulateOptions,
    dense: bool,
    every: usize,
    modal: bool,
) -> Result<TimeResponse> {
    #[cfg(not(test))]
    let _ = dense;
    let n_steps = check(o)?;
    let np = cl.feedback.loops.len();
    let limit: Vec<f64> = match o.max_voltage.len() {
        0 => vec![f64::INFINITY; np],
        1 => vec![o.max_voltage[0]; np],
        n if n == np => o.max_voltage.clone(),
        n => {
            return Err(invalid(
                "--max-voltage",
                format!("{n} limits"),
                &format!("one limit, or one per patch ({np})"),
            ))
        }
    };
    let real = &cl.realization;
    let sys = loop_system(real, cl.sensor_rows(), &cl.feedback);
    let ns = sys.n_plant;
    let nx = sys.a.nrows();
    let nz = nx + 2 + np;
    let b_re: Vec<f64> = real.b_f.iter().map(|b| b.re).collect();
    let b_im: Vec<f64> = real.b_f.iter().map(|b| b.im).collect();
    if b_re.iter().chain(&b_im).all(|v| *v == 0.0) {
        return Err(invalid(
            "excitation",
            "no load",
            "a nonzero pressure or point force to excite the beam",
        ));
    }
    if !matches!(o.input, Input::Burst { .. }) && b_im.iter().any(|v| *v != 0.0) {
        return Err(invalid(
            "excitation.point_force.phase_deg",
            "a phase other than 0 or 180",
            "0 or 180 for an impulse or a step (a phase has a meaning only for a tone: use --input burst)",
        ));
    }
    let omega = match o.input {
        Input::Burst { freq_hz, .. } => 2.0 * PI * freq_hz,
        _ => 0.0,
    };
    let n2 = real.n_second_order();
    let n_q = real
        .coordinates
        .iter()
        .filter(|c| !matches!(c, Coordinate::Dissipation(_)))
        .count();
    // Dissipation rate x2^T D x2, D = -(the velocity block of A).
    let mut q_d = Mat::<f64>::zeros(nz, nz);
    for j in 0..n2 {
        for i in 0..n2 {
            q_d[(n2 + i, n2 + j)] = -0.5 * (real.a[(n2 + i, n2 + j)] + real.a[(n2 + j, n2 + i)]);
        }
    }
    // Load power (B_re e0 + B_im e1) . x.
    let mut q_f = Mat::<f64>::zeros(nz, nz);
    for i in 0..ns {
        for (e, b) in [(nx, b_re[i]), (nx + 1, b_im[i])] {
            q_f[(i, e)] += 0.5 * b;
            q_f[(e, i)] += 0.5 * b;
        }
    }
    let unlimited = limit.iter().all(|v| *v == f64::INFINITY);
    if modal && unlimited && !dense {
        let yd: Vec<Vec<f64>> = cl
            .sensor_rows()
            .iter()
            .map(|c| real.displacement_row(c))
            .collect();
        let problem = crate::simulate_modal::ModalProblem {
            sys: &sys,
            n2,
            n_q,
            b_re: &b_re,
            b_im: &b_im,
            omega,
            input: o.input,
            h: o.step_s,
            n_steps,
            every,
            yd: &yd,
            n_states: nz,
        };
        if let Some(r) = crate::simulate_modal::run(&problem) {
            return Ok(r);
        }
    }
    let plan = Plan {
        sys,
        nx,
        nz,
        omega,
        b_re,
        b_im,
        q_d,
        q_f,
    };
    let yd: Vec<Vec<f64>> = cl
        .sensor_rows()
        .iter()
        .map(|c| real.displacement_row(c))
        .collect();

    // Initial state.
    let mut z = vec![0.0; nz];
    let mut load_work = 0.0;
    let burst_end = match o.input {
        Input::Impulse => {
            z[..ns].copy_from_slice(&plan.b_re);
            load_work = 0.5 * plan.b_re.iter().map(|v| v * v).sum::<f64>();
            None
        }
        Input::Step => {
            z[nx] = 1.0;
            None
        }
        Input::Burst { freq_hz, cycles } => {
            z[nx + 1] = 1.0;
            Some(cycles / freq_hz)
        }
    };
    let h = o.step_s;
    let n_samples = n_steps / every + 2;
    let mut out = TimeResponse {
        sensor: vec![Vec::with_capacity(n_samples); np],
        voltage: vec![Vec::with_capacity(n_samples); np],
        n_states: nz,
        ..Default::default()
    };
    let mut cache: HashMap<Vec<i8>, Step> = HashMap::new();
    let mut pattern = vec![0i8; np];
    let mut scratch = Scratch::new(nz);
    let (mut dissipated, mut actuator) = (0.0, 0.0);
    let mut ended = false;
    // The interval step `every h`, where no limit can act.
    let interval = (every > 1 && unlimited).then(|| plan.step(&vec![0i8; np], every as f64 * h));
    let mut n = 0;
    loop {
        let t = n as f64 * h;
        let sample = n % every == 0 || n == n_steps;
        // Saturation pattern and voltages at the step's start.
        let mut any = false;
        for k in 0..np {
            let v_free: f64 = -(0..nx).map(|j| plan.sys.k[(k, j)] * z[j]).sum::<f64>();
            let vm = limit[k];
            let (p, v) = if v_free.abs() > vm {
                (v_free.signum() as i8, vm * v_free.signum())
            } else {
                (0, v_free)
            };
            pattern[k] = p;
            z[nx + 2 + k] = if p == 0 { 0.0 } else { v };
            any |= p != 0;
            if sample {
                out.voltage[k].push(v);
                out.sensor[k].push(yd[k].iter().zip(&z[..ns]).map(|(a, b)| a * b).sum());
            }
        }
        if !v_finite(&z) {
            return Err(ControlError::Numerical {
                what: format!("the time response grew beyond floating point at t = {t} s (an unstable closed loop)"),
            });
        }
        if sample {
            push_sample(
                &mut out,
                &z,
                o.input,
                nx,
                ns,
                n_q,
                t,
                [load_work, actuator, dissipated],
            );
        }
        if n == n_steps {
            break;
        }
        if any {
            out.saturated_steps += 1;
        }
        let mut flows = |st: &Step, z: &mut Vec<f64>| {
            #[cfg(test)]
            let (d, a, f) = if dense {
                apply_dense(st, z, &mut scratch.y)
            } else {
                apply(st, z, &mut scratch)
            };
            #[cfg(not(test))]
            let (d, a, f) = apply(st, z, &mut scratch);
            (d, a, f)
        };
        // A whole interval at once: no limit, and no burst end inside it.
        let t_next = (n + every) as f64 * h;
        let burst_clear = match burst_end {
            Some(te) => ended || te > t_next * (1.0 + 1e-9),
            None => true,
        };
        if let (Some(st), true, true) = (
            &interval,
            n % every == 0,
            n + every <= n_steps && burst_clear,
        ) {
            let (d, a, f) = flows(st, &mut z);
            dissipated += d;
            actuator += a;
            load_work += f;
            n += every;
            continue;
        }
        let end_inside = match burst_end {
            Some(te) if !ended && te < t + h * (1.0 - 1e-9) => Some(te - t),
            _ => None,
        };
        let mut flows = |st: &Step, z: &mut Vec<f64>| {
            let (d, a, f) = flows(st, z);
            dissipated += d;
            actuator += a;
            load_work += f;
        };
        match end_inside {
            Some(h1) => {
                // The burst ends inside this step: two sub-steps, the load off between.
                if h1 > 0.0 {
                    flows(&plan.step(&pattern, h1), &mut z);
                }
                z[nx] = 0.0;
                z[nx + 1] = 0.0;
                ended = true;
                flows(&plan.step(&pattern, h - h1), &mut z);
            }
            None => {
                // A new pattern's step is made once (no allocation per step).
                if !cache.contains_key(&pattern) {
                    cache.insert(pattern.clone(), plan.step(&pattern, h));
                }
                flows(&cache[&pattern], &mut z);
                if let Some(te) = burst_end {
                    if !ended && te <= t + h * (1.0 + 1e-9) {
                        z[nx] = 0.0;
                        z[nx + 1] = 0.0;
                        ended = true;
                    }
                }
            }
        }
        n += 1;
    }
    Ok(out)
}

/// Records the sample at `t` (the sensors and voltages are pushed by the caller).
#[allow(clippy::too_many_arguments)]
fn push_sample(
    out: &mut TimeResponse,
    z: &[f64],
    input: Input,
    nx: usize,
    ns: usize,
    n_q: usize,
    t: f64,
    [load_work, actuator, dissipated]: [f64; 3],
) {
    out.time_s.push(t);
    out.load_factor.push(match input {
        Input::Impulse => 0.0,
        _ => z[nx],
    });
    out.kinetic_energy_j
        .push(0.5 * z[ns / 2..ns / 2 + n_q].iter().map(|v| v * v).sum::<f64>());
    out.stored_energy_j
        .push(0.5 * z[..ns].iter().map(|v| v * v).sum::<f64>());
    out.load_work_j.push(load_work);
    out.actuator_work_j.push(actuator);
    out.dissipated_j.push(dissipated);
}

fn v_finite(z: &[f64]) -> bool {
    z.iter().all(|v| v.is_finite() && v.abs() < 1e150)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Feedback, HostDamping, Sensor};
    use acld_core::{scenarios, Layout};

    /// The packed per-step kernel against the stacked dense product it replaced, on
    /// the same propagators: every sample of every output to 1e-10 of its series' peak.
    #[test]
    fn packed_stepping_equals_the_dense_stepping() {
        let layout = Layout::new(scenarios::builtin("paper-cantilever").unwrap()).unwrap();
        let mut fb = Feedback::common(1, Sensor::Point { xi: 1.0 }, 3e5, 5.0);
        fb.cutoff_hz = Some(3000.0);
        let cl = ClosedLoop::new(&layout, fb, HostDamping::Reject).unwrap();
        let burst = Input::Burst {
            freq_hz: 30.0,
            cycles: 2.5,
        };
        for (input, vmax) in [
            (burst, vec![]),
            (burst, vec![0.02]),
            (Input::Step, vec![0.01]),
            (Input::Impulse, vec![]),
        ] {
            let o = SimulateOptions {
                input,
                duration_s: 0.1,
                step_s: 1e-4,
                max_voltage: vmax.clone(),
            };
            let a = run(&cl, &o, false, 1, false).unwrap();
            let b = run(&cl, &o, true, 1, false).unwrap();
            if !vmax.is_empty() {
                assert!(a.saturated_steps > 0, "{input:?}: the limit never acted");
            }
            assert_eq!(a.saturated_steps, b.saturated_steps);
            let series: [(&str, &[f64], &[f64]); 8] = [
                ("sensor", &a.sensor[0], &b.sensor[0]),
                ("voltage", &a.voltage[0], &b.voltage[0]),
                ("kinetic", &a.kinetic_energy_j, &b.kinetic_energy_j),
                ("stored", &a.stored_energy_j, &b.stored_energy_j),
                ("load work", &a.load_work_j, &b.load_work_j),
                ("actuator work", &a.actuator_work_j, &b.actuator_work_j),
                ("dissipated", &a.dissipated_j, &b.dissipated_j),
                ("load", &a.load_factor, &b.load_factor),
            ];
            for (name, x, y) in series {
                assert_eq!(x.len(), y.len());
                let peak = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let worst = x
                    .iter()
                    .zip(y)
                    .map(|(p, q)| (p - q).abs())
                    .fold(0.0, f64::max);
                assert!(
                    worst <= 1e-10 * peak,
                    "{input:?} {vmax:?} {name}: {worst:e} of {peak:e}"
                );
            }
        }
    }
}
