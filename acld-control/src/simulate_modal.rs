//! The unlimited closed loop's time response in a real block-diagonal eigenbasis.
//!
//! With no voltage limit the loop is linear and time-invariant: `X' = A X + B_e e` with
//! `A = A_p - B_v K` and the load's generator `e` (`e' = G e`). With `A = W L W^-1`
//! (`L` real, a `2 x 2` block `[[a, b], [-b, a]]` per conjugate pair `a +- ib`) and the
//! forced part `X_p = P e` (`A P - P G = -B_e`), the coordinates `zeta = [xi; e]`,
//! `X = W xi + P e`, evolve by `zeta' = D zeta`, `D = diag(L, G)`: a step is a rotation
//! and a decay per block, `O(nx)`. The outputs and energies are rows and quadratic
//! forms in `zeta`, evaluated for a block of samples at once by matrix-matrix products.
//!
//! The works are exact integrals, not quadratures: for a rate `zeta^T S zeta` the
//! block Lyapunov equation `D^T N + N D = -S` (solvable block by block where
//! `lambda_i + lambda_j != 0`: every pair of a stable loop, except the generator's own
//! block) gives `int_0^t zeta^T S zeta = zeta(0)^T N zeta(0) - zeta(t)^T N zeta(t)`,
//! and the generator's own block (`e^T S_ee e`, a constant plus a tone at `2 w`) is
//! integrated in closed form. The dissipation, the actuators' work and the load's work
//! are three independent forms (the energy balance checks them against the stored
//! energy; nothing is inferred from it).
//!
//! Used where the loop is stable and its eigenbasis is well-conditioned (checked by
//! its residuals); otherwise, and with a voltage limit, the caller steps `exp(F h)`.

use crate::feedback::LoopSystem;
use crate::simulate::{Input, TimeResponse};
use faer::linalg::matmul::matmul;
use faer::linalg::solvers::Solve;
use faer::{Accum, Mat, Par};

/// Samples evaluated by one matrix-matrix product.
const BLOCK: usize = 256;

/// A mode is left out of a sample's products where its part of `X` is below this
/// share of the largest `X` met (far below the rounding of what it would add).
const ALIVE: f64 = 1e-17;

/// Rows of a tile of the symmetric forms.
const TILE: usize = 32;

/// What the modal run needs from the caller.
pub(crate) struct ModalProblem<'a> {
    pub sys: &'a LoopSystem,
    /// `n2`: second-order coordinates (the plant's velocity rows start there).
    pub n2: usize,
    /// Coordinates of `q` (the kinetic energy's rows `n2..n2 + n_q`).
    pub n_q: usize,
    pub b_re: &'a [f64],
    pub b_im: &'a [f64],
    /// The burst's `w` (0 otherwise).
    pub omega: f64,
    pub input: Input,
    pub h: f64,
    pub n_steps: usize,
    pub every: usize,
    /// Each loop's displacement row on the plant states.
    pub yd: &'a [Vec<f64>],
    /// The reported state dimension.
    pub n_states: usize,
}

/// A block of `L` (or the generator): `[[a, b], [-b, a]]` at `start` (size 2), or `a`
/// (size 1).
#[derive(Clone, Copy)]
struct Block {
    start: usize,
    size: usize,
    a: f64,
    b: f64,
}

fn max_abs(m: &Mat<f64>) -> f64 {
    let mut a = 0.0f64;
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            a = a.max(m[(i, j)].abs());
        }
    }
    a
}

fn mul(a: &Mat<f64>, b: &Mat<f64>) -> Mat<f64> {
    let mut c = Mat::<f64>::zeros(a.nrows(), b.ncols());
    matmul(
        c.as_mut(),
        Accum::Replace,
        a.as_ref(),
        b.as_ref(),
        1.0,
        Par::Seq,
    );
    c
}

fn tmul(a: &Mat<f64>, b: &Mat<f64>) -> Mat<f64> {
    let mut c = Mat::<f64>::zeros(a.ncols(), b.ncols());
    matmul(
        c.as_mut(),
        Accum::Replace,
        a.transpose(),
        b.as_ref(),
        1.0,
        Par::Seq,
    );
    c
}

/// Solves the `n x n` (`n <= 4`, row-major) system `m x = r` by Gaussian elimination
/// with partial pivoting; `None` if singular.
fn solve_small(m: &mut [f64; 16], r: &mut [f64; 4], n: usize) -> Option<()> {
    for c in 0..n {
        let p = (c..n).max_by(|&a, &b| m[a * 4 + c].abs().total_cmp(&m[b * 4 + c].abs()))?;
        if m[p * 4 + c] == 0.0 {
            return None;
        }
        if p != c {
            for j in 0..n {
                m.swap(c * 4 + j, p * 4 + j);
            }
            r.swap(c, p);
        }
        for i in c + 1..n {
            let f = m[i * 4 + c] / m[c * 4 + c];
            for j in c..n {
                m[i * 4 + j] -= f * m[c * 4 + j];
            }
            r[i] -= f * r[c];
        }
    }
    for c in (0..n).rev() {
        let mut s = r[c];
        for j in c + 1..n {
            s -= m[c * 4 + j] * r[j];
        }
        r[c] = s / m[c * 4 + c];
    }
    Some(())
}

/// The block's matrix entry `(i, j)` (local indices).
fn entry(b: &Block, i: usize, j: usize) -> f64 {
    match (b.size, i, j) {
        (1, _, _) => b.a,
        (_, 0, 0) | (_, 1, 1) => b.a,
        (_, 0, 1) => b.b,
        _ => -b.b,
    }
}

/// `X` of `D_i^T X + X D_j = -S_ij` (the `di x dj` block at `(bi.start, bj.start)`),
/// written into `n`; `false` if the small system is singular.
fn lyapunov_block(bi: &Block, bj: &Block, s: &Mat<f64>, n: &mut Mat<f64>) -> bool {
    let (di, dj) = (bi.size, bj.size);
    let dim = di * dj;
    let mut m = [0.0; 16];
    let mut r = [0.0; 4];
    // Unknown x[p + di q] = X[p, q].
    for q in 0..dj {
        for p in 0..di {
            let row = p + di * q;
            r[row] = -s[(bi.start + p, bj.start + q)];
            // (D_i^T X)[p, q] = sum_k D_i[k, p] X[k, q]
            for k in 0..di {
                m[row * 4 + k + di * q] += entry(bi, k, p);
            }
            // (X D_j)[p, q] = sum_k X[p, k] D_j[k, q]
            for k in 0..dj {
                m[row * 4 + p + di * k] += entry(bj, k, q);
            }
        }
    }
    if solve_small(&mut m, &mut r, dim).is_none() {
        return false;
    }
    for q in 0..dj {
        for p in 0..di {
            n[(bi.start + p, bj.start + q)] = r[p + di * q];
        }
    }
    true
}

/// Per block, the multipliers of a step of `dt`: `(c, s)` with the block's new
/// `[p, q] = [c p + s q, -s p + c q]` (size 1: `p c`).
fn step_of(blocks: &[Block], dt: f64) -> Vec<(f64, f64)> {
    blocks
        .iter()
        .map(|b| {
            let r = (b.a * dt).exp();
            if b.size == 1 {
                (r, 0.0)
            } else {
                let (s, c) = (b.b * dt).sin_cos();
                (r * c, r * s)
            }
        })
        .collect()
}

fn advance(blocks: &[Block], m: &[(f64, f64)], z: &mut [f64]) {
    for (b, &(c, s)) in blocks.iter().zip(m) {
        let i = b.start;
        if b.size == 1 {
            z[i] *= c;
        } else {
            let (p, q) = (z[i], z[i + 1]);
            z[i] = c * p + s * q;
            z[i + 1] = -s * p + c * q;
        }
    }
}

/// `z^T N z` of a dense symmetric `n`.
fn form(n: &Mat<f64>, z: &[f64]) -> f64 {
    let mut s = 0.0;
    for j in 0..z.len() {
        if z[j] != 0.0 {
            let c: f64 = (0..z.len()).map(|i| n[(i, j)] * z[i]).sum();
            s += c * z[j];
        }
    }
    s
}

/// A symmetric form's integral: its Lyapunov solution `N` (the generator's own block
/// zero) and that block of the rate, integrated in closed form.
struct Work {
    n: Mat<f64>,
    s_ee: [f64; 4],
}

impl Work {
    /// `int_0^t e^T S_ee e` with `e = (sin w t, cos w t)` (a burst), `(1, 0)` (a step),
    /// 0 (an impulse).
    fn generator_part(&self, input: Input, omega: f64, t: f64) -> f64 {
        let [s00, s01, _, s11] = self.s_ee;
        match input {
            Input::Impulse => 0.0,
            Input::Step => s00 * t,
            Input::Burst { .. } => {
                let (s2, c2) = (2.0 * omega * t).sin_cos();
                0.5 * (s00 + s11) * t
                    + (s11 - s00) / (4.0 * omega) * s2
                    + s01 * (1.0 - c2) / (2.0 * omega)
            }
        }
    }
}

/// The response of [`crate::simulate::simulate_sampled`] with no limit, or `None`
/// where the modal path does not apply (an unstable or defective loop, an
/// ill-conditioned eigenbasis).
pub(crate) fn run(p: &ModalProblem<'_>) -> Option<TimeResponse> {
    let sys = p.sys;
    let ns = sys.n_plant;
    let nx = sys.a.nrows();
    let np = sys.k.nrows();
    let nz = nx + 2;
    let a = sys.closed();
    let (values, vecs) = crate::eigen::real_eigen(&a, true).ok()?;
    let vecs = vecs?;
    if values.iter().any(|l| l.re >= 0.0) {
        return None;
    }
    // The real basis: a pair's Re w, Im w (A [u v] = [u v] [[a, b], [-b, a]]).
    let mut w = Mat::<f64>::zeros(nx, nx);
    let mut blocks = Vec::with_capacity(nx + 1);
    let mut j = 0;
    while j < nx {
        let l = values[j];
        if l.im == 0.0 {
            for i in 0..nx {
                w[(i, j)] = vecs[(i, j)].re;
            }
            blocks.push(Block {
                start: j,
                size: 1,
                a: l.re,
                b: 0.0,
            });
            j += 1;
        } else {
            if j + 1 >= nx || values[j + 1] != l.conj() {
                return None;
            }
            for i in 0..nx {
                w[(i, j)] = vecs[(i, j)].re;
                w[(i, j + 1)] = vecs[(i, j)].im;
            }
            blocks.push(Block {
                start: j,
                size: 2,
                a: l.re,
                b: l.im,
            });
            j += 2;
        }
    }
    let winv = w.partial_piv_lu().solve(Mat::<f64>::identity(nx, nx));
    // The basis certified by its residuals: A W = W L and W W^-1 = I.
    let mut lam = Mat::<f64>::zeros(nx, nx);
    for b in &blocks {
        for i in 0..b.size {
            for k in 0..b.size {
                lam[(b.start + i, b.start + k)] = entry(b, i, k);
            }
        }
    }
    // W L column by column (L is block diagonal); W W^-1 on a probe vector.
    let mut wl = Mat::<f64>::zeros(nx, nx);
    for b in &blocks {
        for k in 0..b.size {
            for i in 0..b.size {
                let l = lam[(b.start + i, b.start + k)];
                for r in 0..nx {
                    wl[(r, b.start + k)] += w[(r, b.start + i)] * l;
                }
            }
        }
    }
    let res = max_abs(&(mul(&a, &w) - wl));
    let probe = Mat::from_fn(nx, 1, |i, _| 1.0 + (i % 7) as f64 / 7.0);
    let inv = max_abs(&(mul(&w, &mul(&winv, &probe)) - &probe)) / 2.0;
    let cond = max_abs(&w) * max_abs(&winv) * nx as f64;
    if !(res <= 1e-11 * max_abs(&a) * max_abs(&w) * nx as f64 && inv <= 1e-10 && cond < 1e8) {
        return None;
    }
    // The generator block.
    let gen = Block {
        start: nx,
        size: 2,
        a: 0.0,
        b: p.omega,
    };
    // P~ = W^-1 P: L P~ - P~ G = -W^-1 B_e, block by block.
    let b_e = Mat::from_fn(
        nx,
        2,
        |i, c| {
            if i < ns {
                [p.b_re, p.b_im][c][i]
            } else {
                0.0
            }
        },
    );
    let bt = mul(&winv, &b_e);
    let mut pt = Mat::<f64>::zeros(nx, 2);
    for b in &blocks {
        let d = b.size;
        let mut m = [0.0; 16];
        let mut r = [0.0; 4];
        // x[i + d c] = P~[start + i, c]; (L_b P~_b)[i, c] - (P~_b G)[i, c] = -B~[i, c].
        for c in 0..2 {
            for i in 0..d {
                let row = i + d * c;
                r[row] = -bt[(b.start + i, c)];
                for k in 0..d {
                    m[row * 4 + k + d * c] += entry(b, i, k);
                }
                for k in 0..2 {
                    m[row * 4 + i + d * k] -= entry(&gen, k, c);
                }
            }
        }
        solve_small(&mut m, &mut r, 2 * d)?;
        for c in 0..2 {
            for i in 0..d {
                pt[(b.start + i, c)] = r[i + d * c];
            }
        }
    }
    let pmat = mul(&w, &pt);
    // Tz: [X; e] = Tz zeta.
    let tz = Mat::from_fn(nz, nz, |i, j| match (i < nx, j < nx) {
        (true, true) => w[(i, j)],
        (true, false) => pmat[(i, j - nx)],
        (false, true) => 0.0,
        (false, false) => f64::from(u8::from(i == j)),
    });
    // The rates as forms in zeta: the dissipation x2^T D x2 (D on the plant's
    // velocity rows), the actuators' power x^T B_v V with V = -K X (rank 2 np), the
    // load's (B_e e) . x (generator rows only).
    let n2 = p.n2;
    let tv = Mat::from_fn(n2, nz, |i, j| tz[(n2 + i, j)]);
    let d = Mat::from_fn(n2, n2, |i, j| {
        -0.5 * (sys.a[(n2 + i, n2 + j)] + sys.a[(n2 + j, n2 + i)])
    });
    let s_d = tmul(&tv, &mul(&d, &tv));
    let u = Mat::from_fn(np, nz, |k, j| {
        (0..ns).map(|i| sys.b_v[(i, k)] * tz[(i, j)]).sum()
    });
    let kt = Mat::from_fn(np, nz, |k, j| {
        (0..nx).map(|i| sys.k[(k, i)] * tz[(i, j)]).sum()
    });
    let mut s_v = tmul(&u, &kt);
    s_v = (&s_v + s_v.transpose()) * faer::Scale(-0.5);
    let mut s_f = Mat::<f64>::zeros(nz, nz);
    for c in 0..2 {
        for j in 0..nz {
            let r: f64 = (0..ns).map(|i| b_e[(i, c)] * tz[(i, j)]).sum();
            s_f[(nx + c, j)] += 0.5 * r;
            s_f[(j, nx + c)] += 0.5 * r;
        }
    }
    let mut all = blocks.clone();
    all.push(gen);
    let work = |s: &Mat<f64>| -> Option<Work> {
        let mut n = Mat::<f64>::zeros(nz, nz);
        for (x, bi) in all.iter().enumerate() {
            for bj in &all[x..] {
                if bi.start == nx && bj.start == nx {
                    continue;
                }
                if !lyapunov_block(bi, bj, s, &mut n) {
                    return None;
                }
            }
        }
        for j in 0..nz {
            for i in j + 1..nz {
                n[(i, j)] = n[(j, i)];
            }
        }
        Some(Work {
            n,
            s_ee: [
                s[(nx, nx)],
                0.5 * (s[(nx, nx + 1)] + s[(nx + 1, nx)]),
                0.5 * (s[(nx, nx + 1)] + s[(nx + 1, nx)]),
                s[(nx + 1, nx + 1)],
            ],
        })
    };
    let works = [work(&s_d)?, work(&s_v)?, work(&s_f)?];
    if works.iter().any(|wk| !(max_abs(&wk.n).is_finite())) {
        return None;
    }

    // The rows evaluated per sample: the sensors, the voltages, the load work's
    // generator rows (its N has no xi-xi block).
    let rows_sensor = 0;
    let rows_volt = np;
    let rows_load = 2 * np;
    let n_rows = 2 * np + 2;
    let mut out_rows = Mat::<f64>::zeros(n_rows, nz);
    for k in 0..np {
        for j in 0..nz {
            let mut s = 0.0;
            let mut v = 0.0;
            for i in 0..nx {
                let t = tz[(i, j)];
                if i < ns {
                    s += p.yd[k][i] * t;
                }
                v -= sys.k[(k, i)] * t;
            }
            out_rows[(rows_sensor + k, j)] = s;
            out_rows[(rows_volt + k, j)] = v;
        }
    }
    for c in 0..2 {
        for j in 0..nx {
            out_rows[(rows_load + c, j)] = works[2].n[(nx + c, j)];
        }
    }
    // The stored and kinetic energies' forms `|x|^2 / 2` over the plant's rows and over
    // the velocities of `q`.
    let energy = |r0: usize, r1: usize| {
        let t = Mat::from_fn(r1 - r0, nz, |i, j| tz[(r0 + i, j)]);
        let mut g = tmul(&t, &t);
        g *= faer::Scale(0.5);
        g
    };
    let forms_of = [energy(0, ns), energy(n2, n2 + p.n_q)];
    let forms_of = [&forms_of[0], &forms_of[1], &works[0].n, &works[1].n];
    // In the products, the generator first and then the modes slowest-decaying first
    // (`perm[new] = old`), so that the modes still alive are a prefix: a mode whose
    // part of `X` has decayed below `ALIVE` of the largest `X` met is left out of the
    // products (its share is below rounding; the propagation keeps it).
    let mut order: Vec<&Block> = blocks.iter().collect();
    order.sort_by(|x, y| y.a.total_cmp(&x.a));
    let mut perm = vec![nx, nx + 1];
    for b in order {
        perm.extend(b.start..b.start + b.size);
    }
    let weight: Vec<f64> = (0..nz)
        .map(|j| {
            let own = if j >= nx { 1.0 } else { 0.0 };
            ((0..nx).map(|i| tz[(i, j)] * tz[(i, j)]).sum::<f64>() + own).sqrt()
        })
        .collect();
    let out_rows = Mat::from_fn(n_rows, nz, |i, j| out_rows[(i, perm[j])]);
    // The stored, kinetic, dissipation and actuator forms by tiles of the upper
    // triangle (the off-diagonal tiles doubled): tile row t holds rows t0..t1 of the
    // four, columns t0.., so that a prefix of `m` modes costs about `2 m^2` a sample.
    let tiles: Vec<(usize, usize, Mat<f64>)> = (0..nz)
        .step_by(TILE)
        .map(|t0| {
            let t1 = (t0 + TILE).min(nz);
            let h = t1 - t0;
            let m = Mat::from_fn(4 * h, nz - t0, |r, c| {
                let (f, i) = (r / h, t0 + r % h);
                let j = t0 + c;
                let v = forms_of[f][(perm[i], perm[j])];
                if j < t1 {
                    v
                } else {
                    2.0 * v
                }
            });
            (t0, t1, m)
        })
        .collect();

    // The initial state and the burst's end.
    let mut zeta = vec![0.0; nz];
    let mut impulse_work = 0.0;
    let mut burst_end = None;
    match p.input {
        Input::Impulse => {
            for i in 0..nx {
                zeta[i] = (0..ns).map(|k| winv[(i, k)] * p.b_re[k]).sum();
            }
            impulse_work = 0.5 * p.b_re.iter().map(|v| v * v).sum::<f64>();
        }
        Input::Step | Input::Burst { .. } => {
            let e = if matches!(p.input, Input::Step) {
                [1.0, 0.0]
            } else {
                [0.0, 1.0]
            };
            zeta[nx] = e[0];
            zeta[nx + 1] = e[1];
            for i in 0..nx {
                zeta[i] = -(pt[(i, 0)] * e[0] + pt[(i, 1)] * e[1]);
            }
            if let Input::Burst { freq_hz, cycles } = p.input {
                let te = cycles / freq_hz;
                // An end within 1e-9 h of a step's end is at it (as the stepping has it).
                let k = (te / p.h).round();
                burst_end = Some(if (te - k * p.h).abs() <= 1e-9 * p.h {
                    k * p.h
                } else {
                    te
                });
            }
        }
    }
    let mut offset: [f64; 3] = std::array::from_fn(|f| form(&works[f].n, &zeta));
    // The generator's integrals frozen at the burst's end.
    let mut frozen: Option<[f64; 3]> = None;

    let h = p.h;
    let samples: Vec<usize> = (0..=p.n_steps)
        .filter(|n| n % p.every == 0 || *n == p.n_steps)
        .collect();
    let mut out = TimeResponse {
        sensor: vec![Vec::with_capacity(samples.len()); np],
        voltage: vec![Vec::with_capacity(samples.len()); np],
        n_states: p.n_states,
        eigenbasis: true,
        ..Default::default()
    };
    let regular = step_of(&all, p.every as f64 * h);
    let mut zb = Mat::<f64>::zeros(nz, BLOCK);
    let mut yb = Mat::<f64>::zeros(n_rows, BLOCK);
    let mut tb = Mat::<f64>::zeros(4 * TILE, BLOCK);
    // Per column: the offsets and generator parts of the three works.
    let mut meta: Vec<([f64; 3], [f64; 3])> = Vec::with_capacity(BLOCK);
    let mut last = 0usize;
    let generator = |f: usize, t: f64| works[f].generator_part(p.input, p.omega, t);
    let mut scale = 0.0f64;
    for chunk in samples.chunks(BLOCK) {
        meta.clear();
        // The alive prefix of the block's samples.
        let mut alive = 2;
        for (c, &n) in chunk.iter().enumerate() {
            if n > last {
                let (ta, tb_) = (last as f64 * h, n as f64 * h);
                match burst_end {
                    Some(te) if frozen.is_none() && te <= tb_ => {
                        advance(&all, &step_of(&all, te - ta), &mut zeta);
                        let before: [f64; 3] = std::array::from_fn(|f| form(&works[f].n, &zeta));
                        frozen = Some(std::array::from_fn(|f| generator(f, te)));
                        for i in 0..nx {
                            zeta[i] += pt[(i, 0)] * zeta[nx] + pt[(i, 1)] * zeta[nx + 1];
                        }
                        zeta[nx] = 0.0;
                        zeta[nx + 1] = 0.0;
                        for f in 0..3 {
                            offset[f] += form(&works[f].n, &zeta) - before[f];
                        }
                        advance(&all, &step_of(&all, tb_ - te), &mut zeta);
                    }
                    _ if n - last == p.every => advance(&all, &regular, &mut zeta),
                    _ => advance(&all, &step_of(&all, tb_ - ta), &mut zeta),
                }
                last = n;
            }
            if !zeta.iter().all(|v| v.is_finite()) {
                return None;
            }
            let t = n as f64 * h;
            let gp = frozen.unwrap_or_else(|| std::array::from_fn(|f| generator(f, t)));
            meta.push((offset, gp));
            for (i, &o) in perm.iter().enumerate() {
                zb[(i, c)] = zeta[o];
            }
            scale = scale.max(zeta.iter().zip(&weight).map(|(z, w)| z.abs() * w).sum());
            let thr = ALIVE * scale;
            if let Some(i) = (alive..nz)
                .rev()
                .find(|&i| zeta[perm[i]].abs() * weight[perm[i]] > thr)
            {
                alive = i + 1;
            }
        }
        let nc = chunk.len();
        let m = alive;
        let zc = zb.as_ref().submatrix(0, 0, m, nc);
        matmul(
            yb.as_mut().subcols_mut(0, nc),
            Accum::Replace,
            out_rows.as_ref().subcols(0, m),
            zc,
            1.0,
            Par::Seq,
        );
        let mut forms = vec![[0.0f64; 4]; nc];
        for (t0, t1, tile) in tiles.iter().filter(|t| t.0 < m) {
            let hgt = t1 - t0;
            matmul(
                tb.as_mut().submatrix_mut(0, 0, 4 * hgt, nc),
                Accum::Replace,
                tile.as_ref().subcols(0, m - t0),
                zc.subrows(*t0, m - t0),
                1.0,
                Par::Seq,
            );
            for (c, fc) in forms.iter_mut().enumerate() {
                for r in 0..hgt.min(m - t0) {
                    let z = zb[(t0 + r, c)];
                    for (f, v) in fc.iter_mut().enumerate() {
                        *v += z * tb[(f * hgt + r, c)];
                    }
                }
            }
        }
        for (c, &n) in chunk.iter().enumerate() {
            let (off, gp) = meta[c];
            let e = [zb[(0, c)], zb[(1, c)]];
            let load_form = 2.0 * (e[0] * yb[(rows_load, c)] + e[1] * yb[(rows_load + 1, c)]);
            for k in 0..np {
                out.sensor[k].push(yb[(rows_sensor + k, c)]);
                out.voltage[k].push(yb[(rows_volt + k, c)]);
            }
            out.time_s.push(n as f64 * h);
            out.load_factor.push(match p.input {
                Input::Impulse => 0.0,
                _ => e[0],
            });
            out.stored_energy_j.push(forms[c][0]);
            out.kinetic_energy_j.push(forms[c][1]);
            out.dissipated_j.push(off[0] - forms[c][2] + gp[0]);
            out.actuator_work_j.push(off[1] - forms[c][3] + gp[1]);
            out.load_work_j
                .push(impulse_work + off[2] - load_form + gp[2]);
        }
    }
    Some(out)
}
