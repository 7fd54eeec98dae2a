//! The closed-loop poles as a low-rank update of the open loop's eigenbasis.
//!
//! The loop system (plant states `x`, loop states `z`: a low-pass's or a rational
//! controller's, [`LoopSystem`]) has the gain-independent, block lower triangular
//! open-loop matrix `A = [Ap 0; E Ac]` (the loop states read the plant, the plant does
//! not read them), `B = [Bp; 0]` and `V = -K X`, `K = [Kp Kc]`. Its return difference
//! is `I + G(s)`, `G(s) = (Kp + Kc (s - Ac)^-1 E) (s - Ap)^-1 Bp`, so the closed-loop
//! eigenvalues are the zeros of `p(s) = det(s - Ap) det(s - Ac) det(I + G(s))`. Only the
//! plant is diagonalized (`Ap = W Lambda W^-1`, once per realization): with
//! `Bt = W^-1 Bp` and, per plant mode, `[Kp w_i; E w_i] Bt_i^T`, the plant part is a sum
//! of partial fractions; the loop block's resolvent `(s - Ac)^-1` (a few states) is
//! solved at each `s`. The loop block is not diagonalized: a controller's realization
//! is strongly scaled (`|Kc w| ~ 1e15` against `|W^-1 B| ~ 1e-13` on its modes for a
//! fitted order-4 controller), and its modes' `W^-1 B`, from a solve that is accurate
//! only normwise, carried a 1e-5 relative error into their residues and so into every
//! root (tests/eigenbasis.rs keeps that controller).
//!
//! The zeros are found all at once by the Aberth-Ehrlich iteration started at the
//! open-loop poles (plant and loop block), in `O(n^2 np^2)` a sweep (against the dense
//! Hessenberg/QR's `10 n^3`), with the conjugate symmetry of a real matrix kept (the
//! roots of the upper half-plane and the real axis are iterated, their conjugates
//! mirrored). A plant mode the loop neither drives nor sees keeps its pole exactly.
//! Where the iteration does not converge (or the eigenbasis is ill-conditioned) the
//! caller falls back to the dense QR: the answer is the same either way
//! (`tests/eigenbasis.rs` compares the two).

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

const ZERO: c64 = c64::new(0.0, 0.0);

/// The eigenbasis of the gain-independent open-loop plant of a loop system, and its
/// loop block.
#[derive(Clone, Debug)]
pub(crate) struct OpenLoopBasis {
    /// The open-loop matrix it decomposes (to check that a law's matches).
    a: Mat<f64>,
    /// Plant states.
    ns: usize,
    /// Loop states.
    nl: usize,
    /// Every plant eigenvalue, as the dense QR of `Ap` gives them.
    values: Vec<c64>,
    /// The plant representatives: eigenvalues with `Im > 0` and the real ones (indices
    /// into `values`), each complex one standing for its conjugate too.
    upper: Vec<usize>,
    /// The plant's right eigenvectors (columns, `ns x ns`).
    w: Mat<c64>,
    /// `W^-1 Bp` (`ns x np`).
    bt: Mat<c64>,
    /// `E W` (`nl x ns`): what the loop states read of each plant mode.
    ew: Mat<c64>,
    /// `Ac` (`nl x nl`, row-major).
    ac: Vec<c64>,
    /// The loop block's eigenvalues (the QR of `Ac`), and its representatives.
    loop_values: Vec<c64>,
    loop_upper: Vec<usize>,
    /// Per plant representative, then per loop representative: a quarter of the
    /// distance to the nearest other open-loop pole (bounds the first step).
    reach: Vec<f64>,
}

fn recip(z: c64) -> c64 {
    let d = z.re * z.re + z.im * z.im;
    c64::new(z.re / d, -z.im / d)
}

/// The representatives of `values` (`Im >= 0`), or `None` if the eigenvalues with
/// `Im < 0` are not the exact conjugates of those with `Im > 0`.
fn representatives(values: &[c64]) -> Option<Vec<usize>> {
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
    (pos == neg).then_some(upper)
}

impl OpenLoopBasis {
    /// Decomposes the open loop of `sys`; `None` where the eigenbasis is not usable
    /// (a failed decomposition, a singular or ill-conditioned `W`, eigenvalues not in
    /// exact conjugate pairs, or an `A` that is not block lower triangular), and the
    /// dense QR is used for every gain. Also every open-loop eigenvalue (the plant's,
    /// then the loop block's).
    pub(crate) fn new(sys: &LoopSystem) -> Option<(OpenLoopBasis, Vec<c64>)> {
        let n = sys.a.nrows();
        let ns = sys.n_plant;
        let nl = n.checked_sub(ns)?;
        let np = sys.b_v.ncols();
        let upper_right = (ns..n).any(|j| (0..ns).any(|i| sys.a[(i, j)] != 0.0));
        let driven_loop = (ns..n).any(|i| (0..np).any(|k| sys.b_v[(i, k)] != 0.0));
        if upper_right || driven_loop {
            return None;
        }
        let ap = Mat::from_fn(ns, ns, |i, j| sys.a[(i, j)]);
        let (values, w) = crate::eigen::real_eigen(&ap, true).ok()?;
        let w = w?;
        let upper = representatives(&values)?;
        let bc = Mat::from_fn(ns, np, |i, k| c64::new(sys.b_v[(i, k)], 0.0));
        let bt = w.partial_piv_lu().solve(&bc);
        // W Bt = B to a residual that certifies the basis (relative to |W| |Bt|).
        let mut worst = 0.0f64;
        for k in 0..np {
            let (mut scale, mut res) = (0.0f64, 0.0f64);
            for i in 0..ns {
                let mut s = -bc[(i, k)];
                let mut a = bc[(i, k)].norm();
                for j in 0..ns {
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
        let ew = Mat::from_fn(nl, ns, |r, i| {
            (0..ns).map(|j| w[(j, i)] * sys.a[(ns + r, j)]).sum::<c64>()
        });
        let ac: Vec<c64> = (0..nl * nl)
            .map(|e| c64::new(sys.a[(ns + e / nl, ns + e % nl)], 0.0))
            .collect();
        let loop_values = if nl > 0 {
            let m = Mat::from_fn(nl, nl, |i, j| sys.a[(ns + i, ns + j)]);
            crate::eigen::real_eigen(&m, false).ok()?.0
        } else {
            Vec::new()
        };
        let loop_upper = representatives(&loop_values)?;
        let all: Vec<c64> = values.iter().chain(&loop_values).copied().collect();
        let reach_of = |i: usize| {
            0.25 * all
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, l)| (l - all[i]).norm())
                .fold(f64::INFINITY, f64::min)
        };
        let reach = upper
            .iter()
            .map(|&i| reach_of(i))
            .chain(loop_upper.iter().map(|&i| reach_of(ns + i)))
            .collect();
        Some((
            OpenLoopBasis {
                a: sys.a.clone(),
                ns,
                nl,
                values,
                upper,
                w,
                bt,
                ew,
                ac,
                loop_values,
                loop_upper,
                reach,
            },
            all,
        ))
    }

    /// What the loop reads of plant mode `i`: `[Kp w_i; E w_i]` (`np + nl`).
    fn readout(&self, sys: &LoopSystem, i: usize) -> Vec<c64> {
        let (ns, nl, np) = (self.ns, self.nl, sys.k.nrows());
        let col = self.w.col(i);
        let mut e = vec![ZERO; np + nl];
        for (k, ek) in e.iter_mut().enumerate().take(np) {
            for j in 0..ns {
                let kj = sys.k[(k, j)];
                if kj != 0.0 {
                    *ek += col[j] * kj;
                }
            }
        }
        for r in 0..nl {
            e[np + r] = self.ew[(r, i)];
        }
        e
    }

    /// Plant mode `i`'s residue block `[Kp w_i; E w_i] Bt_i^T` (`(np + nl) x np`,
    /// row-major).
    fn residue_block(&self, sys: &LoopSystem, i: usize) -> Vec<c64> {
        let np = sys.k.nrows();
        let e = self.readout(sys, i);
        (0..e.len() * np)
            .map(|x| e[x / np] * self.bt[(i, x % np)])
            .collect()
    }

    /// `Kc` (`np x nl`, row-major).
    fn kc(&self, sys: &LoopSystem) -> Vec<c64> {
        let (ns, nl) = (self.ns, self.nl);
        (0..sys.k.nrows() * nl)
            .map(|x| c64::new(sys.k[(x / nl, ns + x % nl)], 0.0))
            .collect()
    }

    /// The eigenvalues of `A - B K` for the loop system `sys` (its `A` must be the
    /// decomposed one), in no particular order; `None` if the iteration fails (the
    /// caller then uses the dense QR).
    pub(crate) fn closed_loop(&self, sys: &LoopSystem) -> Option<Vec<c64>> {
        if sys.a != self.a || sys.k.ncols() != self.ns + self.nl {
            return None;
        }
        let np = sys.k.nrows();
        let kc = self.kc(sys);
        let mut out: Vec<c64> = Vec::new();
        // The iterated poles: the plant's that the loop drives and sees, then the loop
        // block's; the others stay (and their conjugates).
        let mut poles: Vec<c64> = Vec::new();
        let mut reach: Vec<f64> = Vec::new();
        let mut moving: Vec<(usize, Vec<c64>)> = Vec::new();
        for (r, &i) in self.upper.iter().enumerate() {
            let b = self.residue_block(sys, i);
            if b.iter().all(|v| v.norm() == 0.0) {
                out.push(self.values[i]);
                if self.values[i].im > 0.0 {
                    out.push(self.values[i].conj());
                }
            } else {
                poles.push(self.values[i]);
                reach.push(self.reach[r]);
                moving.push((i, b));
            }
        }
        for (r, &i) in self.loop_upper.iter().enumerate() {
            // A repeated loop pole (one low-pass on every loop) has no reach: its roots
            // start apart, by a small share of its size.
            let mu = self.loop_values[i];
            let spread = 1e-4 * mu.norm() * (1.0 + 0.37 * r as f64);
            poles.push(mu);
            reach.push(self.reach[self.upper.len() + r].max(spread));
        }
        // A plant pole's root that has not left it is the pole (the coupling moved it by
        // less than an ulp); a loop pole's is not (its roots start off it).
        let sticky: Vec<bool> = (0..poles.len()).map(|k| k < moving.len()).collect();
        let mut ret = ReturnRatio::new(&moving, &self.values, &kc, &self.ac, np, self.nl);
        // The first-order step of each root: the trace of its pole's residue in
        // `G`, `tr (Kp w_i + Kc (lambda_i - Ac)^-1 E w_i) Bt_i^T` for a plant pole, and
        // `eps tr G(mu + eps)` for a loop pole `mu` (`eps` a tenth of its reach: nearer
        // a repeated pole, the companion block's resolvent is singular to rounding).
        let (mut g, mut gp) = (vec![ZERO; np * np], vec![ZERO; np * np]);
        let mut shift: Vec<c64> = Vec::with_capacity(poles.len());
        for (k, (_, b)) in moving.iter().enumerate() {
            ret.resolvent(poles[k]);
            let mut tr = ZERO;
            for d in 0..np {
                tr += b[d * np + d];
                for r in 0..self.nl {
                    tr += ret.phi[d * self.nl + r] * b[(np + r) * np + d];
                }
            }
            shift.push(tr);
        }
        for k in moving.len()..poles.len() {
            let eps = c64::new(0.1 * reach[k].min(poles[k].norm()), 0.0);
            ret.eval(poles[k] + eps, &mut g, &mut gp);
            let s = eps * (0..np).map(|d| g[d * np + d]).sum::<c64>();
            shift.push(if s == ZERO { -eps } else { s });
        }
        for (s, r) in shift.iter_mut().zip(&reach) {
            if !(s.re.is_finite() && s.im.is_finite()) {
                *s = ZERO;
            } else if s.norm() > *r {
                *s *= *r / s.norm();
            }
        }
        // Real poles' roots kept real first; where two of them must meet and leave the
        // axis as a pair, again with those free; where a pair must meet on the axis and
        // split into two real roots, every root on its own (no mirroring).
        let mut roots_of = |mode| aberth(&poles, &shift, &reach, &sticky, &mut ret, np, mode);
        if let Some(roots) = roots_of(Mode::RealAxis).or_else(|| roots_of(Mode::FreeReal)) {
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
            let (mut all_p, mut all_s, mut all_reach, mut all_sticky) =
                (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            for k in 0..poles.len() {
                all_p.push(poles[k]);
                all_s.push(shift[k]);
                all_reach.push(reach[k]);
                all_sticky.push(sticky[k]);
                if poles[k].im != 0.0 {
                    all_p.push(poles[k].conj());
                    all_s.push(shift[k].conj());
                    all_reach.push(reach[k]);
                    all_sticky.push(sticky[k]);
                }
            }
            let each = Mode::Each;
            for mut z in aberth(&all_p, &all_s, &all_reach, &all_sticky, &mut ret, np, each)? {
                if z.im.abs() <= 1e-10 * z.norm() {
                    z.im = 0.0;
                }
                out.push(z);
            }
        }
        (out.len() == self.ns + self.nl).then_some(out)
    }
}

impl OpenLoopBasis {
    /// [`OpenLoopBasis::closed_loop`] with the right eigenvectors (columns, in the
    /// loop system's coordinates): for a root `mu`, the plant's modal coordinates
    /// `y = (mu - Lambda)^-1 Bt c` with `c` the null vector of `I + G(mu)` (1 for one
    /// patch), `x = W y` (one product of `ns x ns` matrices for all of them) and the
    /// loop states `z = (mu - Ac)^-1 E x`.
    pub(crate) fn closed_loop_vectors(&self, sys: &LoopSystem) -> Option<(Vec<c64>, Mat<c64>)> {
        let values = self.closed_loop(sys)?;
        let (ns, nl, np) = (self.ns, self.nl, sys.k.nrows());
        let n = ns + nl;
        // Every plant mode's residue block (not only the representatives').
        let everyone: Vec<(usize, Vec<c64>)> =
            (0..ns).map(|i| (i, self.residue_block(sys, i))).collect();
        let kc = self.kc(sys);
        let mut ret = ReturnRatio::new(&[], &self.values, &kc, &self.ac, np, nl);
        let mut y = Mat::<c64>::zeros(ns, n);
        let mut zl = Mat::<c64>::zeros(nl, n);
        let mut g = vec![ZERO; np * np];
        for (c, &mu) in values.iter().enumerate() {
            if self.loop_values.contains(&mu) {
                return None;
            }
            ret.resolvent(mu);
            if let Some(j) = self.values.iter().position(|l| *l == mu) {
                // The open-loop pole itself: its own vector, if the loop does not see it
                // or also drives it (then the coupling moved it by less than an ulp).
                let seen = self.readout(sys, j).iter().any(|v| v.norm() != 0.0);
                let driven = (0..np).any(|k| self.bt[(j, k)].norm() != 0.0);
                if seen && !driven {
                    return None;
                }
                y[(j, c)] = c64::new(1.0, 0.0);
            } else {
                // I + G(mu), row-major.
                g.iter_mut().for_each(|v| *v = ZERO);
                for (i, b) in &everyone {
                    let d = recip(mu - self.values[*i]);
                    for (e, gv) in g.iter_mut().enumerate() {
                        let (a, col) = (e / np, e % np);
                        let mut t = b[a * np + col];
                        for r in 0..nl {
                            t += ret.phi[a * nl + r] * b[(np + r) * np + col];
                        }
                        *gv += t * d;
                    }
                }
                for d in 0..np {
                    g[d * np + d] += 1.0;
                }
                let cv = null_vector(&mut g, np);
                for i in 0..ns {
                    let mut s = ZERO;
                    for (b, cb) in cv.iter().enumerate() {
                        s += self.bt[(i, b)] * cb;
                    }
                    y[(i, c)] = s * recip(mu - self.values[i]);
                }
            }
            // z = (mu - Ac)^-1 E W y.
            for r in 0..nl {
                let ey: c64 = (0..ns).map(|i| self.ew[(r, i)] * y[(i, c)]).sum();
                for q in 0..nl {
                    zl[(q, c)] += ret.psi[q * nl + r] * ey;
                }
            }
        }
        let mut x = Mat::<c64>::zeros(n, n);
        faer::linalg::matmul::matmul(
            x.as_mut().subrows_mut(0, ns),
            faer::Accum::Replace,
            self.w.as_ref(),
            y.as_ref(),
            c64::new(1.0, 0.0),
            faer::Par::Seq,
        );
        for c in 0..n {
            for q in 0..nl {
                x[(ns + q, c)] = zl[(q, c)];
            }
        }
        let finite =
            (0..n).all(|c| (0..n).all(|i| x[(i, c)].re.is_finite() && x[(i, c)].im.is_finite()));
        finite.then_some((values, x))
    }
}

/// The return ratio `G(s) = (Kp + Kc (s - Ac)^-1 E) (s - Ap)^-1 Bp` and `G'(s)` from the
/// plant representatives' residue blocks (each complex one with its conjugate), the
/// loop block by its resolvent (Gauss-Jordan with partial pivoting, in place).
struct ReturnRatio<'a> {
    blocks: &'a [(usize, Vec<c64>)],
    kc: &'a [c64],
    ac: &'a [c64],
    /// The plant poles of `blocks`.
    poles: Vec<c64>,
    np: usize,
    nl: usize,
    /// `(s - Ac)^-1`, `Kc (s - Ac)^-1` and `Kc (s - Ac)^-2` (row-major) at the last
    /// `s` resolved.
    psi: Vec<c64>,
    phi: Vec<c64>,
    phi2: Vec<c64>,
    work: Vec<c64>,
    t: Vec<c64>,
    tp: Vec<c64>,
}

impl<'a> ReturnRatio<'a> {
    fn new(
        blocks: &'a [(usize, Vec<c64>)],
        values: &[c64],
        kc: &'a [c64],
        ac: &'a [c64],
        np: usize,
        nl: usize,
    ) -> ReturnRatio<'a> {
        ReturnRatio {
            blocks,
            kc,
            ac,
            poles: blocks.iter().map(|(i, _)| values[*i]).collect(),
            np,
            nl,
            psi: vec![ZERO; nl * nl],
            phi: vec![ZERO; np * nl],
            phi2: vec![ZERO; np * nl],
            work: vec![ZERO; nl * nl],
            t: vec![ZERO; (np + nl) * np],
            tp: vec![ZERO; (np + nl) * np],
        }
    }

    /// `psi = (s - Ac)^-1`, `phi = Kc psi`, `phi2 = phi psi`.
    fn resolvent(&mut self, s: c64) {
        let nl = self.nl;
        if nl == 0 {
            return;
        }
        for e in 0..nl * nl {
            let d = if e / nl == e % nl { s } else { ZERO };
            self.work[e] = d - self.ac[e];
            self.psi[e] = if e / nl == e % nl {
                c64::new(1.0, 0.0)
            } else {
                ZERO
            };
        }
        let (m, inv) = (&mut self.work, &mut self.psi);
        for c in 0..nl {
            let p = (c..nl)
                .max_by(|&a, &b| m[a * nl + c].norm().total_cmp(&m[b * nl + c].norm()))
                .unwrap_or(c);
            if p != c {
                for j in 0..nl {
                    m.swap(c * nl + j, p * nl + j);
                    inv.swap(c * nl + j, p * nl + j);
                }
            }
            let piv = recip(m[c * nl + c]);
            for j in 0..nl {
                m[c * nl + j] *= piv;
                inv[c * nl + j] *= piv;
            }
            for r in 0..nl {
                if r != c {
                    let f = m[r * nl + c];
                    if f != ZERO {
                        for j in 0..nl {
                            let (mc, ic) = (m[c * nl + j], inv[c * nl + j]);
                            m[r * nl + j] -= f * mc;
                            inv[r * nl + j] -= f * ic;
                        }
                    }
                }
            }
        }
        for a in 0..self.np {
            for j in 0..nl {
                self.phi[a * nl + j] = (0..nl)
                    .map(|q| self.kc[a * nl + q] * self.psi[q * nl + j])
                    .sum();
            }
            for j in 0..nl {
                self.phi2[a * nl + j] = (0..nl)
                    .map(|q| self.phi[a * nl + q] * self.psi[q * nl + j])
                    .sum();
            }
        }
    }

    /// `G(s)` into `g` and `G'(s)` into `gp` (`np x np`, row-major).
    fn eval(&mut self, s: c64, g: &mut [c64], gp: &mut [c64]) {
        let (np, nl) = (self.np, self.nl);
        self.t.iter_mut().for_each(|v| *v = ZERO);
        self.tp.iter_mut().for_each(|v| *v = ZERO);
        for ((_, r), &l) in self.blocks.iter().zip(&self.poles) {
            let c = recip(s - l);
            let c2 = c * c;
            for (e, re) in r.iter().enumerate() {
                self.t[e] += c * re;
                self.tp[e] -= c2 * re;
            }
            if l.im != 0.0 {
                let c = recip(s - l.conj());
                let c2 = c * c;
                for (e, re) in r.iter().enumerate() {
                    let re = re.conj();
                    self.t[e] += c * re;
                    self.tp[e] -= c2 * re;
                }
            }
        }
        g[..np * np].copy_from_slice(&self.t[..np * np]);
        gp[..np * np].copy_from_slice(&self.tp[..np * np]);
        if nl == 0 {
            return;
        }
        self.resolvent(s);
        // G += phi T_loop; G' += phi T'_loop - phi2 T_loop (d/ds psi = -psi^2).
        for a in 0..np {
            for b in 0..np {
                let (mut v, mut vp, mut w) = (ZERO, ZERO, ZERO);
                for r in 0..nl {
                    let f = self.phi[a * nl + r];
                    v += f * self.t[(np + r) * np + b];
                    vp += f * self.tp[(np + r) * np + b];
                    w += self.phi2[a * nl + r] * self.t[(np + r) * np + b];
                }
                g[a * np + b] += v;
                gp[a * np + b] += vp - w;
            }
        }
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

/// The zeros of `prod (s - lambda_i) det(I + G(s))` over the open-loop `poles`
/// (representatives, each complex one with its conjugate, or every one, as [`Mode`]
/// says) by Aberth-Ehrlich, root `k` started at `poles[k] - shift[k]` (`shift`: the
/// first-order step, at most `reach_k`); a `sticky` pole's root that starts on it
/// stays.
fn aberth(
    poles: &[c64],
    shift: &[c64],
    reach: &[f64],
    sticky: &[bool],
    ret: &mut ReturnRatio<'_>,
    np: usize,
    mode: Mode,
) -> Option<Vec<c64>> {
    let real = mode == Mode::RealAxis;
    let top = poles.iter().fold(0.0f64, |a, l| a.max(l.norm()));
    let m = poles.len();
    let mut z: Vec<c64> = (0..m)
        .map(|k| {
            let s = poles[k] - shift[k];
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
    let mut g = vec![ZERO; np * np];
    let mut gp = vec![ZERO; np * np];
    for sweep in 0..MAX_SWEEPS {
        let mut active = 0;
        for k in 0..m {
            if done[k] {
                continue;
            }
            active += 1;
            let s = z[k];
            if s == poles[k] && sticky[k] {
                // The pole itself to rounding: its coupling moved it by less than an ulp.
                done[k] = true;
                continue;
            }
            ret.eval(s, &mut g, &mut gp);
            let mut pair_sum = ZERO;
            let mut own = ZERO;
            for j in 0..m {
                let (l, zj) = (poles[j], z[j]);
                let mirrored = l.im != 0.0 && mode != Mode::Each;
                for copy in 0..1 + usize::from(mirrored) {
                    let conj = copy == 1;
                    let (l, zj) = if conj { (l.conj(), zj.conj()) } else { (l, zj) };
                    let c = recip(s - l);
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
