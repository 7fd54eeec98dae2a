//! The closed-loop poles as a low-rank update of the open loop's eigenbasis.
//!
//! The loop system's open-loop matrix `A` (plant and loop states, [`LoopSystem::a`]) does
//! not depend on the gains; only `V = -K X` does. With `A = W Lambda W^-1` computed once
//! per realization, the closed-loop matrix `A - B K` has the eigenvalues of
//! `Lambda - Bt Kt` (`Bt = W^-1 B`, `Kt = K W`): a diagonal plus a rank-`np` update,
//! whose eigenvalues are the zeros of the characteristic polynomial
//! `p(s) = prod_i (s - lambda_i) det(I + G(s))`, `G(s) = sum_i Kt_i Bt_i^T / (s - lambda_i)`
//! (the loop's return difference, in partial fractions). They are found all at once by
//! the Aberth-Ehrlich iteration started at the open-loop poles, in `O(n^2 np^2)` a sweep
//! (against the dense Hessenberg/QR's `10 n^3`), with the conjugate symmetry of a real
//! matrix kept (the roots of the upper half-plane and the real axis are iterated, their
//! conjugates mirrored). A mode the loop neither drives nor sees (`Kt_i Bt_i^T = 0`)
//! keeps its pole exactly. Where the iteration does not converge (or the eigenbasis is
//! ill-conditioned) the caller falls back to the dense QR: the answer is the same
//! either way (`tests/eigenbasis.rs` compares the two).

use crate::feedback::LoopSystem;
use faer::linalg::solvers::Solve;
use faer::Mat;
use num_complex::Complex64 as c64;

/// Most Aberth sweeps before giving up (and falling back to the dense QR).
const MAX_SWEEPS: usize = 80;

/// A root is converged when its last correction is below this share of its size.
const STEP_TOL: f64 = 4.0 * f64::EPSILON;

/// After a few sweeps, a root whose correction is below this share of the largest
/// open-loop `|lambda|` is converged too: the dense QR's eigenvalues carry an absolute
/// error of about `eps |A|`, and a multiple root converges only linearly.
const STALL_TOL: f64 = 1e-15;

/// The eigenbasis of the gain-independent open-loop matrix of a loop system.
#[derive(Clone, Debug)]
pub(crate) struct OpenLoopBasis {
    /// The open-loop matrix it decomposes (to check that a law's matches).
    a: Mat<f64>,
    /// Every eigenvalue, as the dense QR gives them.
    pub(crate) values: Vec<c64>,
    /// The representatives: eigenvalues with `Im > 0` and the real ones (indices into
    /// the columns of `w`), each complex one standing for its conjugate too.
    upper: Vec<usize>,
    /// Right eigenvectors (columns).
    w: Mat<c64>,
    /// `W^-1 B` (`n x np`).
    bt: Mat<c64>,
    /// Per representative: a quarter of the distance to the nearest other pole (bounds
    /// the first step).
    reach: Vec<f64>,
}

fn recip(z: c64) -> c64 {
    let d = z.re * z.re + z.im * z.im;
    c64::new(z.re / d, -z.im / d)
}

impl OpenLoopBasis {
    /// Decomposes the open loop of `sys`; `None` where the eigenbasis is not usable
    /// (a failed decomposition, a singular or ill-conditioned `W`, or eigenvalues not in
    /// exact conjugate pairs), and the dense QR is used for every gain.
    pub(crate) fn new(sys: &LoopSystem) -> Option<(OpenLoopBasis, Vec<c64>)> {
        let (values, w) = crate::eigen::real_eigen(&sys.a, true).ok()?;
        let w = w?;
        let n = values.len();
        let np = sys.b_v.ncols();
        // Pair each Im < 0 eigenvalue with an exact conjugate among the Im > 0 ones.
        let mut upper = Vec::new();
        let (mut pos, mut neg) = (Vec::new(), Vec::new());
        for (i, l) in values.iter().enumerate() {
            match l.im.partial_cmp(&0.0)? {
                std::cmp::Ordering::Greater => pos.push(*l),
                std::cmp::Ordering::Less => neg.push(l.conj()),
                std::cmp::Ordering::Equal => {}
            }
            if l.im >= 0.0 {
                upper.push(i);
            }
        }
        let key = |a: &c64, b: &c64| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im));
        pos.sort_by(key);
        neg.sort_by(key);
        if pos != neg {
            return None;
        }
        let bc = Mat::from_fn(n, np, |i, k| c64::new(sys.b_v[(i, k)], 0.0));
        let bt = w.partial_piv_lu().solve(&bc);
        // W Bt = B to a residual that certifies the basis (relative to |W| |Bt|).
        let mut worst = 0.0f64;
        for k in 0..np {
            let (mut scale, mut res) = (0.0f64, 0.0f64);
            for i in 0..n {
                let mut s = -bc[(i, k)];
                let mut a = bc[(i, k)].norm();
                for j in 0..n {
                    s += w[(i, j)] * bt[(j, k)];
                    a += w[(i, j)].norm() * bt[(j, k)].norm();
                }
                res = res.max(s.norm());
                scale = scale.max(a);
            }
            if !(res.is_finite() && scale.is_finite()) {
                return None;
            }
            worst = worst.max(res / scale.max(f64::MIN_POSITIVE));
        }
        if worst > 1e-11 {
            return None;
        }
        let reach = upper
            .iter()
            .map(|&i| {
                let d = values
                    .iter()
                    .enumerate()
                    .filter(|&(j, _)| j != i)
                    .map(|(_, l)| (l - values[i]).norm())
                    .fold(f64::INFINITY, f64::min);
                0.25 * d
            })
            .collect();
        Some((
            OpenLoopBasis {
                a: sys.a.clone(),
                values: values.clone(),
                upper,
                w,
                bt,
                reach,
            },
            values,
        ))
    }

    /// The eigenvalues of `A - B K` for the loop system `sys` (its `A` must be the
    /// decomposed one), in no particular order; `None` if the iteration fails (the
    /// caller then uses the dense QR).
    pub(crate) fn closed_loop(&self, sys: &LoopSystem) -> Option<Vec<c64>> {
        if sys.a != self.a || sys.k.ncols() != self.w.nrows() {
            return None;
        }
        let np = sys.k.nrows();
        let n = self.w.nrows();
        // Kt = K W (np x n) and each representative's residue R_i = Kt_i Bt_i^T.
        let mut residues: Vec<(usize, Vec<c64>)> = Vec::with_capacity(self.upper.len());
        let mut fixed: Vec<c64> = Vec::new();
        for &i in &self.upper {
            let col = self.w.col(i);
            let kt: Vec<c64> = (0..np)
                .map(|k| {
                    let mut s = c64::new(0.0, 0.0);
                    for j in 0..n {
                        let kj = sys.k[(k, j)];
                        if kj != 0.0 {
                            s += col[j] * kj;
                        }
                    }
                    s
                })
                .collect();
            let r: Vec<c64> = (0..np * np)
                .map(|e| kt[e / np] * self.bt[(i, e % np)])
                .collect();
            if r.iter().all(|v| v.norm() == 0.0) {
                // Neither driven nor seen: the pole stays (and its conjugate).
                fixed.push(self.values[i]);
                if self.values[i].im > 0.0 {
                    fixed.push(self.values[i].conj());
                }
            } else {
                residues.push((i, r));
            }
        }
        let poles: Vec<c64> = residues.iter().map(|(i, _)| self.values[*i]).collect();
        let reach: Vec<f64> = residues
            .iter()
            .map(|(i, _)| self.reach[self.upper.iter().position(|u| u == i).unwrap_or(0)])
            .collect();
        // Real poles' roots kept real first; where two of them must meet and leave the
        // axis as a pair, again with those free; where a pair must meet on the axis and
        // split into two real roots, every root on its own (no mirroring).
        let mut out = fixed;
        if let Some(roots) = aberth(&poles, &residues, &reach, np, Mode::RealAxis)
            .or_else(|| aberth(&poles, &residues, &reach, np, Mode::FreeReal))
        {
            for (k, mut z) in roots.into_iter().enumerate() {
                if poles[k].im == 0.0 {
                    if z.im.abs() <= 1e-10 * z.norm() {
                        z.im = 0.0;
                    }
                    out.push(z);
                } else {
                    out.push(z);
                    out.push(z.conj());
                }
            }
        } else {
            let (mut all_p, mut all_r, mut all_reach) = (Vec::new(), Vec::new(), Vec::new());
            for (k, (i, r)) in residues.iter().enumerate() {
                all_p.push(poles[k]);
                all_r.push((*i, r.clone()));
                all_reach.push(reach[k]);
                if poles[k].im != 0.0 {
                    all_p.push(poles[k].conj());
                    all_r.push((*i, r.iter().map(|v| v.conj()).collect()));
                    all_reach.push(reach[k]);
                }
            }
            for mut z in aberth(&all_p, &all_r, &all_reach, np, Mode::Each)? {
                if z.im.abs() <= 1e-10 * z.norm() {
                    z.im = 0.0;
                }
                out.push(z);
            }
        }
        (out.len() == n).then_some(out)
    }
}

impl OpenLoopBasis {
    /// [`OpenLoopBasis::closed_loop`] with the right eigenvectors (columns, in the
    /// loop system's coordinates): for a root `mu`, `y = (mu - Lambda)^-1 Bt c` with
    /// `c` the null vector of `I + G(mu)` (1 for one patch), and `x = W y` (one
    /// product of `n x n` matrices for all of them).
    pub(crate) fn closed_loop_vectors(&self, sys: &LoopSystem) -> Option<(Vec<c64>, Mat<c64>)> {
        let values = self.closed_loop(sys)?;
        let (n, np) = (self.w.nrows(), sys.k.nrows());
        // K W, every column.
        let kt = Mat::from_fn(np, n, |k, i| {
            let col = self.w.col(i);
            let mut s = c64::new(0.0, 0.0);
            for j in 0..n {
                let kj = sys.k[(k, j)];
                if kj != 0.0 {
                    s += col[j] * kj;
                }
            }
            s
        });
        let mut y = Mat::<c64>::zeros(n, n);
        let mut g = vec![c64::new(0.0, 0.0); np * np];
        for (c, &mu) in values.iter().enumerate() {
            if let Some(j) = self.values.iter().position(|l| *l == mu) {
                // The open-loop pole itself: its own vector, if the loop does not see it
                // or also drives it (then the coupling moved it by less than an ulp).
                let seen = (0..np).any(|k| kt[(k, j)].norm() != 0.0);
                let driven = (0..np).any(|k| self.bt[(j, k)].norm() != 0.0);
                if seen && !driven {
                    return None;
                }
                y[(j, c)] = c64::new(1.0, 0.0);
                continue;
            }
            // I + G(mu), row-major.
            g.iter_mut().for_each(|v| *v = c64::new(0.0, 0.0));
            for i in 0..n {
                let d = recip(mu - self.values[i]);
                for a in 0..np {
                    let ka = kt[(a, i)] * d;
                    for b in 0..np {
                        g[a * np + b] += ka * self.bt[(i, b)];
                    }
                }
            }
            for d in 0..np {
                g[d * np + d] += 1.0;
            }
            let cv = null_vector(&mut g, np);
            for i in 0..n {
                let mut s = c64::new(0.0, 0.0);
                for (b, cb) in cv.iter().enumerate() {
                    s += self.bt[(i, b)] * cb;
                }
                y[(i, c)] = s * recip(mu - self.values[i]);
            }
        }
        let mut x = Mat::<c64>::zeros(n, n);
        faer::linalg::matmul::matmul(
            x.as_mut(),
            faer::Accum::Replace,
            self.w.as_ref(),
            y.as_ref(),
            c64::new(1.0, 0.0),
            faer::Par::Seq,
        );
        let finite =
            (0..n).all(|c| (0..n).all(|i| x[(i, c)].re.is_finite() && x[(i, c)].im.is_finite()));
        finite.then_some((values, x))
    }
}

/// A null vector of the nearly singular `np x np` (row-major) `m`: Gaussian elimination
/// with partial pivoting, the last pivot taken as zero, back substitution.
fn null_vector(m: &mut [c64], np: usize) -> Vec<c64> {
    if np == 1 {
        return vec![c64::new(1.0, 0.0)];
    }
    for c in 0..np {
        let p = (c..np)
            .max_by(|&a, &b| m[a * np + c].norm().total_cmp(&m[b * np + c].norm()))
            .unwrap_or(c);
        if p != c {
            for j in 0..np {
                m.swap(c * np + j, p * np + j);
            }
        }
        let piv = m[c * np + c];
        if piv.norm() == 0.0 {
            continue;
        }
        for r in c + 1..np {
            let f = m[r * np + c] / piv;
            for j in 0..np {
                let mc = m[c * np + j];
                m[r * np + j] -= f * mc;
            }
        }
    }
    // U x = 0 with x_last = 1 (U's last pivot is the zero one, to rounding).
    let mut x = vec![c64::new(0.0, 0.0); np];
    x[np - 1] = c64::new(1.0, 0.0);
    for c in (0..np - 1).rev() {
        let mut s = c64::new(0.0, 0.0);
        for k in c + 1..np {
            s -= m[c * np + k] * x[k];
        }
        let piv = m[c * np + c];
        x[c] = if piv.norm() == 0.0 {
            c64::new(1.0, 0.0)
        } else {
            s / piv
        };
    }
    x
}

/// How the Aberth iteration treats the conjugate symmetry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    /// A complex pole's root stands for its conjugate too; a real pole's stays real.
    RealAxis,
    /// As `RealAxis`, a real pole's root free to leave the axis.
    FreeReal,
    /// Every root on its own (`poles` lists every pole, conjugates included).
    Each,
}

/// `det(I + G)` and `tr((I + G)^-1 G')` of the small `np x np` (row-major) `G`, `G'`,
/// by Gaussian elimination with partial pivoting.
fn log_derivative(g: &mut [c64], gp: &[c64], np: usize) -> c64 {
    if np == 1 {
        return gp[0] / (c64::new(1.0, 0.0) + g[0]);
    }
    // M = I + G; solve M X = G', return tr X.
    let mut m: Vec<c64> = g.to_vec();
    for d in 0..np {
        m[d * np + d] += 1.0;
    }
    let mut x: Vec<c64> = gp.to_vec();
    for c in 0..np {
        let p = (c..np)
            .max_by(|&a, &b| m[a * np + c].norm().total_cmp(&m[b * np + c].norm()))
            .unwrap_or(c);
        if p != c {
            for j in 0..np {
                m.swap(c * np + j, p * np + j);
                x.swap(c * np + j, p * np + j);
            }
        }
        let piv = m[c * np + c];
        for r in c + 1..np {
            let f = m[r * np + c] / piv;
            for j in 0..np {
                let (mc, xc) = (m[c * np + j], x[c * np + j]);
                m[r * np + j] -= f * mc;
                x[r * np + j] -= f * xc;
            }
        }
    }
    for c in (0..np).rev() {
        for j in 0..np {
            let mut s = x[c * np + j];
            for k in c + 1..np {
                s -= m[c * np + k] * x[k * np + j];
            }
            x[c * np + j] = s / m[c * np + c];
        }
    }
    (0..np).map(|d| x[d * np + d]).sum()
}

/// The zeros of `prod (s - lambda_i) det(I + sum_i R_i / (s - lambda_i))` over the
/// representatives `poles` (each complex one with its conjugate, whose residue is the
/// conjugate) by Aberth-Ehrlich, root `k` started at `lambda_k - tr R_k` (at most
/// `reach_k` from it), as [`Mode`] says.
fn aberth(
    poles: &[c64],
    residues: &[(usize, Vec<c64>)],
    reach: &[f64],
    np: usize,
    mode: Mode,
) -> Option<Vec<c64>> {
    let real = mode == Mode::RealAxis;
    let top = poles.iter().fold(0.0f64, |a, l| a.max(l.norm()));
    let m = poles.len();
    let mut z: Vec<c64> = (0..m)
        .map(|k| {
            let tr: c64 = (0..np).map(|d| residues[k].1[d * np + d]).sum();
            let step = if tr.norm() > reach[k] {
                tr * (reach[k] / tr.norm())
            } else {
                tr
            };
            let s = poles[k] - step;
            let off = 1e-3 * reach[k].min(s.norm());
            match (poles[k].im == 0.0, mode) {
                (true, Mode::RealAxis) => c64::new(s.re, 0.0),
                (true, Mode::FreeReal) => {
                    let side = if k % 2 == 0 { 1.0 } else { -1.0 };
                    c64::new(s.re, side * off)
                }
                // Off the conjugate symmetry (the golden angle apart), so that a pair
                // can split.
                (_, Mode::Each) => s + c64::from_polar(off, 2.399_963 * k as f64),
                _ => s,
            }
        })
        .collect();
    let mut done = vec![false; m];
    let mut g = vec![c64::new(0.0, 0.0); np * np];
    let mut gp = vec![c64::new(0.0, 0.0); np * np];
    for sweep in 0..MAX_SWEEPS {
        let mut active = 0;
        for k in 0..m {
            if done[k] {
                continue;
            }
            active += 1;
            let s = z[k];
            if s == poles[k] {
                // The pole itself to rounding: its coupling moved it by less than an ulp.
                done[k] = true;
                continue;
            }
            g.iter_mut().for_each(|v| *v = c64::new(0.0, 0.0));
            gp.iter_mut().for_each(|v| *v = c64::new(0.0, 0.0));
            let mut pair_sum = c64::new(0.0, 0.0);
            let mut own = c64::new(0.0, 0.0);
            for j in 0..m {
                let (l, zj, r) = (poles[j], z[j], &residues[j].1);
                let mirrored = l.im != 0.0 && mode != Mode::Each;
                for copy in 0..1 + usize::from(mirrored) {
                    let conj = copy == 1;
                    let (l, zj) = if conj { (l.conj(), zj.conj()) } else { (l, zj) };
                    let c = recip(s - l);
                    let c2 = c * c;
                    for (e, re) in r.iter().enumerate() {
                        let re = if conj { re.conj() } else { *re };
                        g[e] += c * re;
                        gp[e] -= c2 * re;
                    }
                    if j == k && !conj {
                        own = c;
                    } else {
                        // 1/(s - lambda_j) - 1/(s - z_j), without the cancellation.
                        pair_sum += (l - zj) * c * recip(s - zj);
                    }
                }
            }
            let inv = own + pair_sum + log_derivative(&mut g, &gp, np);
            if !(inv.re.is_finite() && inv.im.is_finite()) || inv.norm() == 0.0 {
                return None;
            }
            let mut w = recip(inv);
            if real && poles[k].im == 0.0 {
                // A real pole's root stays real (the correction is real to rounding).
                w.im = 0.0;
            }
            let next = z[k] - w;
            if !(next.re.is_finite() && next.im.is_finite()) {
                return None;
            }
            z[k] = next;
            // Converged: quadratically to an ulp, or (a multiple root, where the
            // convergence is linear) to the dense QR's own absolute accuracy.
            if w.norm() <= STEP_TOL * next.norm() || (sweep >= 8 && w.norm() <= STALL_TOL * top) {
                done[k] = true;
            }
        }
        if active == 0 {
            // A pair that met on the real axis is two real roots, not one twice.
            let merged = mode != Mode::Each
                && (0..m).any(|k| poles[k].im != 0.0 && z[k].im.abs() <= 1e-8 * z[k].norm());
            return (!merged).then_some(z);
        }
    }
    None
}
