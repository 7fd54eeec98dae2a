//! The response-minimizing control under per-patch limits, without a conic
//! solver: `min J(V) = z^H Q z` over `|V_k| <= r_k`, `z = [V, 1]`, `Q` Hermitian
//! positive semidefinite (`(n+1) x (n+1)`).
//!
//! Writing `J = V^H A V + 2 Re(V^H b) + c`:
//! * no limit binding: `V = -A^-1 b` (closed form);
//! * one patch: the minimum of a convex quadratic over a disc lies on its circle
//!   in the direction of `-b`: `V = -r b / |b|` (closed form, exact);
//! * several patches: the Lagrangian dual `g(mu) = c - b^H (A + D_mu)^-1 b - sum mu_k r_k^2`
//!   (`D_mu = diag mu`, `mu >= 0`) is concave with gradient `|V_k(mu)|^2 - r_k^2` at
//!   `V(mu) = -(A + D_mu)^-1 b`; projected Newton maximizes it, and the projection
//!   of `V(mu)` onto the discs is feasible, so `J(V) - g(mu) >= J(V) - J* >= 0` is a
//!   certificate of the answer's accuracy. Strong duality holds (convex, Slater).
//!
//! Patches limited to `r_k = 0` are held at `V_k = 0` and left out of the solve.
//! Every buffer is a fixed array of [`MAX_PATCHES`]: no allocation per call (the
//! layout-design cost calls it at every band point; [`super::Quadratic`] is the
//! general form the `min-*` strategies use, with clarabel under limits).

pub use acld_core::layout::MAX_PATCHES;
use num_complex::Complex64 as c64;

const M: usize = MAX_PATCHES + 1;
const ZERO: c64 = c64 { re: 0.0, im: 0.0 };

/// The Hermitian form of a measure by polarization: `Q_kk = J(c_k)`, and `Q_ij`
/// (`i < j`) from `J(s_i c_i + s_j c_j)` and `J(s_i c_i + j s_j c_j)` on the columns
/// `c_k = cols(k)` scaled to unit measure (`s_k = J(c_k)^-1/2`, 1 where that is 0);
/// `set(i, j, Q_ij)` for `i <= j`. `buf` holds one column, `diag` at least `m` values.
pub(crate) fn polarize<'a>(
    m: usize,
    cols: impl Fn(usize) -> &'a [c64],
    buf: &mut [c64],
    mut measure: impl FnMut(&[c64]) -> f64,
    diag: &mut [f64],
    mut set: impl FnMut(usize, usize, c64),
) {
    let scale = |d: f64| {
        if d > 0.0 && d.is_finite() {
            1.0 / d.sqrt()
        } else {
            1.0
        }
    };
    for k in 0..m {
        diag[k] = measure(cols(k)).max(0.0);
        set(k, k, c64::new(diag[k], 0.0));
    }
    for i in 0..m {
        for j in (i + 1)..m {
            let (si, sj) = (scale(diag[i]), scale(diag[j]));
            let dii = diag[i] * si * si;
            let djj = diag[j] * sj * sj;
            for (b, (ci, cj)) in buf.iter_mut().zip(cols(i).iter().zip(cols(j))) {
                *b = ci * si + cj * sj;
            }
            let re = 0.5 * (measure(buf) - dii - djj);
            for (b, (ci, cj)) in buf.iter_mut().zip(cols(i).iter().zip(cols(j))) {
                *b = ci * si + cj * c64::new(0.0, sj);
            }
            let im = -0.5 * (measure(buf) - dii - djj);
            set(i, j, c64::new(re, im) / (si * sj));
        }
    }
}

/// A Hermitian form `J(z) = z^H Q z` of `z = [V_1 .. V_n, 1]`.
#[derive(Clone, Debug)]
pub struct Quadratic {
    /// Patch count `n` (at most [`MAX_PATCHES`]).
    pub n: usize,
    /// `Q`, row-major with stride `MAX_PATCHES + 1`.
    pub q: [c64; M * M],
}

/// How a minimizer was found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    /// `V = -A^-1 b`: no limit binds.
    ClosedForm,
    /// One patch on its limit: `V = -r b / |b|`.
    Circle,
    /// The dual by projected Newton; `gap` is `J(V) - g(mu) >= 0`.
    Dual {
        /// Newton iterations.
        iterations: usize,
        /// Certificate: primal minus dual value, relative to `max(|J|, scale)`.
        gap: f64,
    },
}

/// Why there is no minimizer.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum LimitError {
    /// `A` singular without a binding limit: the minimizer is not unique.
    #[error("minimizer not unique: the form is singular in the voltages (relative pivot {relative_pivot:e}): some voltages cancel the response without limit; set voltage limits (--max-voltage V, or max_voltage per [[patch]])")]
    Singular {
        /// Smallest Cholesky pivot relative to the largest diagonal entry.
        relative_pivot: f64,
    },
    /// The dual did not reach its tolerance.
    #[error("the dual of the voltage-limited minimum stopped after {iterations} iterations with a relative certificate gap {gap:e}")]
    NoConvergence {
        /// Iterations used.
        iterations: usize,
        /// The last relative gap.
        gap: f64,
    },
}

/// A minimizer: voltages (V) into `v[..n]`, the value `J(V)`, and the method.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Minimum {
    /// `J` at the minimizer.
    pub value: f64,
    /// How it was found.
    pub method: Method,
}

/// Relative certificate gap at which the dual stops.
pub const GAP_TOLERANCE: f64 = 1e-10;

impl Quadratic {
    /// A zero form for `n` patches.
    pub fn zeros(n: usize) -> Quadratic {
        assert!(n <= MAX_PATCHES, "at most {MAX_PATCHES} patches");
        Quadratic {
            n,
            q: [ZERO; M * M],
        }
    }
    /// Entry `Q_ij`.
    #[inline]
    pub fn at(&self, i: usize, j: usize) -> c64 {
        self.q[i * M + j]
    }
    /// Sets `Q_ij` and `Q_ji = conj(Q_ij)`.
    #[inline]
    pub fn set(&mut self, i: usize, j: usize, v: c64) {
        self.q[i * M + j] = v;
        self.q[j * M + i] = v.conj();
    }

    /// `z^H Q z` at `z = [v, 1]`.
    pub fn value(&self, v: &[c64]) -> f64 {
        let n = self.n;
        let z = |i: usize| if i < n { v[i] } else { c64::new(1.0, 0.0) };
        let mut s = 0.0;
        for i in 0..=n {
            let mut t = ZERO;
            for j in 0..=n {
                t += self.at(i, j) * z(j);
            }
            s += (z(i).conj() * t).re;
        }
        s
    }

    /// `Q` of a measure `J(x)` that is a Hermitian form of `x = sum_k z_k c_k`,
    /// by polarization on the columns scaled to unit measure; `buf` holds one
    /// column, `cols(k)` is column `k` (`k = n` the load's).
    pub fn from_measure<'a>(
        n: usize,
        cols: impl Fn(usize) -> &'a [c64],
        buf: &mut [c64],
        measure: impl FnMut(&[c64]) -> f64,
    ) -> Quadratic {
        let mut out = Quadratic::zeros(n);
        let mut diag = [0.0; M];
        polarize(n + 1, cols, buf, measure, &mut diag, |i, j, v| {
            out.set(i, j, v)
        });
        out
    }

    /// The minimizer under `|V_k| <= limits[k]` (`+inf` for no limit; `None`: no
    /// limit at all), written into `v[..n]`.
    pub fn minimize(&self, limits: Option<&[f64]>, v: &mut [c64]) -> Result<Minimum, LimitError> {
        let n = self.n;
        let inf = [f64::INFINITY; MAX_PATCHES];
        let r = limits.unwrap_or(&inf[..n]);
        // Kept patches: those not held at zero.
        let mut keep = [0usize; MAX_PATCHES];
        let mut p = 0;
        for k in 0..n {
            v[k] = ZERO;
            if r[k] > 0.0 {
                keep[p] = k;
                p += 1;
            }
        }
        if p == 0 {
            return Ok(Minimum {
                value: self.value(&v[..n]),
                method: Method::ClosedForm,
            });
        }
        let mut a = [ZERO; MAX_PATCHES * MAX_PATCHES];
        let mut b = [ZERO; MAX_PATCHES];
        let mut rr = [0.0; MAX_PATCHES];
        for i in 0..p {
            for j in 0..p {
                a[i * MAX_PATCHES + j] = self.at(keep[i], keep[j]);
            }
            b[i] = self.at(keep[i], n);
            rr[i] = r[keep[i]];
        }
        let c = self.at(n, n).re;
        let dmax = (0..p)
            .map(|i| a[i * MAX_PATCHES + i].re)
            .fold(0.0, f64::max);
        let mut x = [ZERO; MAX_PATCHES];
        let write = |x: &[c64], v: &mut [c64]| {
            for i in 0..p {
                v[keep[i]] = x[i];
            }
        };
        // Unconstrained minimizer, if unique and feasible.
        let mut mu = [0.0; MAX_PATCHES];
        let free = solve_shifted(&a, &mu, p, &b, &mut x, dmax);
        if let Ok(()) = free {
            if (0..p).all(|i| x[i].norm() <= rr[i]) {
                write(&x, v);
                return Ok(Minimum {
                    value: self.value(&v[..n]),
                    method: Method::ClosedForm,
                });
            }
        } else if (0..p).all(|i| rr[i].is_infinite()) {
            let Err(relative_pivot) = free else {
                unreachable!()
            };
            return Err(LimitError::Singular { relative_pivot });
        }
        if p == 1 {
            // On the circle |V| = r in the direction of -b (b = 0: any point; take r).
            let bn = b[0].norm();
            x[0] = if bn > 0.0 {
                -b[0] * (rr[0] / bn)
            } else {
                c64::new(rr[0], 0.0)
            };
            write(&x, v);
            return Ok(Minimum {
                value: self.value(&v[..n]),
                method: Method::Circle,
            });
        }
        self.dual(&a, &b, c, &rr, p, dmax, &mut mu, &mut x)
            .map(|m| {
                write(&x, v);
                Minimum {
                    value: self.value(&v[..n]),
                    method: m,
                }
            })
    }

    /// Projected Newton on the dual; `x` gets the projected primal point.
    #[allow(clippy::too_many_arguments)]
    fn dual(
        &self,
        a: &[c64; MAX_PATCHES * MAX_PATCHES],
        b: &[c64; MAX_PATCHES],
        c: f64,
        r: &[f64; MAX_PATCHES],
        p: usize,
        dmax: f64,
        mu: &mut [f64; MAX_PATCHES],
        x: &mut [c64; MAX_PATCHES],
    ) -> Result<Method, LimitError> {
        let limited = |i: usize| r[i].is_finite();
        // Scale of J (for relative gaps) and a start where A + D is definite.
        let bscale = (0..p)
            .filter(|&i| limited(i))
            .map(|i| b[i].norm() / r[i])
            .fold(0.0, f64::max);
        let scale = dmax.max(bscale).max(f64::MIN_POSITIVE);
        for i in 0..p {
            mu[i] = if limited(i) { 1e-6 * scale } else { 0.0 };
        }
        let primal = |xv: &[c64; MAX_PATCHES], xp: &mut [c64; MAX_PATCHES]| -> f64 {
            for i in 0..p {
                let nrm = xv[i].norm();
                xp[i] = if nrm > r[i] {
                    xv[i] * (r[i] / nrm)
                } else {
                    xv[i]
                };
            }
            let mut s = c;
            for i in 0..p {
                let mut t = ZERO;
                for j in 0..p {
                    t += a[i * MAX_PATCHES + j] * xp[j];
                }
                s += (xp[i].conj() * (t + 2.0 * b[i])).re;
            }
            s
        };
        // g(mu) and V(mu); None where A + D is not definite.
        let dual_at = |mu: &[f64; MAX_PATCHES], xv: &mut [c64; MAX_PATCHES]| -> Option<f64> {
            solve_shifted(a, mu, p, b, xv, scale).ok()?;
            // g = c - b^H (A+D)^-1 b - sum mu r^2 = c + b^H V - sum mu r^2.
            let mut g = c;
            for i in 0..p {
                g += (b[i].conj() * xv[i]).re;
                if limited(i) {
                    g -= mu[i] * r[i] * r[i];
                }
            }
            Some(g)
        };
        let mut xv = [ZERO; MAX_PATCHES];
        let mut xp = [ZERO; MAX_PATCHES];
        let mut g = match dual_at(mu, &mut xv) {
            Some(g) => g,
            None => {
                for i in 0..p {
                    mu[i] = if limited(i) { scale } else { 0.0 };
                }
                dual_at(mu, &mut xv).ok_or(LimitError::Singular {
                    relative_pivot: 0.0,
                })?
            }
        };
        let mut best_gap = f64::INFINITY;
        let mut s_inv = [ZERO; MAX_PATCHES * MAX_PATCHES];
        for it in 0..60 {
            let f = primal(&xv, &mut xp);
            let gap = (f - g).max(0.0) / f.abs().max(c.abs()).max(f64::MIN_POSITIVE);
            if gap < best_gap {
                best_gap = gap;
                *x = xp;
            }
            if gap <= GAP_TOLERANCE {
                return Ok(Method::Dual {
                    iterations: it,
                    gap,
                });
            }
            // Gradient and Hessian of g on the free set (mu_k > 0 or ascent direction).
            let mut grad = [0.0; MAX_PATCHES];
            let mut free = [false; MAX_PATCHES];
            for i in 0..p {
                if limited(i) {
                    grad[i] = xv[i].norm_sqr() - r[i] * r[i];
                    free[i] = mu[i] > 0.0 || grad[i] > 0.0;
                }
            }
            inverse_shifted(a, mu, p, &mut s_inv, scale);
            let idx: Vec<usize> = (0..p).filter(|&i| free[i]).collect();
            let q = idx.len();
            if q == 0 {
                break;
            }
            // -H = 2 Re(conj(V_k) S_kl V_l): positive definite; Newton: d = (-H)^-1 grad.
            let mut h = [0.0; MAX_PATCHES * MAX_PATCHES];
            let mut rhs = [0.0; MAX_PATCHES];
            for (ii, &i) in idx.iter().enumerate() {
                for (jj, &j) in idx.iter().enumerate() {
                    h[ii * MAX_PATCHES + jj] =
                        2.0 * (xv[i].conj() * s_inv[i * MAX_PATCHES + j] * xv[j]).re;
                }
                rhs[ii] = grad[i];
            }
            let hmax = (0..q).map(|i| h[i * MAX_PATCHES + i]).fold(0.0, f64::max);
            for i in 0..q {
                h[i * MAX_PATCHES + i] += 1e-13 * hmax;
            }
            let Some(d) = solve_real(&h, q, &rhs) else {
                break;
            };
            // Backtracking on g (ascent), projected onto mu >= 0.
            let mut t = 1.0;
            let mut moved = false;
            let mut trial = *mu;
            let mut xt = [ZERO; MAX_PATCHES];
            for _ in 0..40 {
                for (ii, &i) in idx.iter().enumerate() {
                    trial[i] = (mu[i] + t * d[ii]).max(0.0);
                }
                if let Some(gt) = dual_at(&trial, &mut xt) {
                    if gt >= g {
                        *mu = trial;
                        xv = xt;
                        g = gt;
                        moved = true;
                        break;
                    }
                }
                t *= 0.5;
            }
            if !moved {
                break;
            }
        }
        // Stopped short: accept a small enough certificate.
        if best_gap <= 1e-7 {
            Ok(Method::Dual {
                iterations: 60,
                gap: best_gap,
            })
        } else {
            Err(LimitError::NoConvergence {
                iterations: 60,
                gap: best_gap,
            })
        }
    }
}

/// Solves `(A + diag mu) x = -b` by Cholesky (`p x p`, stride `MAX_PATCHES`);
/// `Err(relative pivot)` when not definite relative to `scale`.
fn solve_shifted(
    a: &[c64; MAX_PATCHES * MAX_PATCHES],
    mu: &[f64; MAX_PATCHES],
    p: usize,
    b: &[c64; MAX_PATCHES],
    x: &mut [c64; MAX_PATCHES],
    scale: f64,
) -> Result<(), f64> {
    let mut l = [ZERO; MAX_PATCHES * MAX_PATCHES];
    cholesky(a, mu, p, &mut l, scale)?;
    let mut y = [ZERO; MAX_PATCHES];
    for i in 0..p {
        let mut s = -b[i];
        for k in 0..i {
            s -= l[i * MAX_PATCHES + k] * y[k];
        }
        y[i] = s / l[i * MAX_PATCHES + i].re;
    }
    for i in (0..p).rev() {
        let mut s = y[i];
        for k in (i + 1)..p {
            s -= l[k * MAX_PATCHES + i].conj() * x[k];
        }
        x[i] = s / l[i * MAX_PATCHES + i].re;
    }
    if x[..p].iter().all(|z| z.re.is_finite() && z.im.is_finite()) {
        Ok(())
    } else {
        Err(0.0)
    }
}

/// `(A + diag mu)^-1` into `out` (assumes definite; rows of zeros otherwise).
fn inverse_shifted(
    a: &[c64; MAX_PATCHES * MAX_PATCHES],
    mu: &[f64; MAX_PATCHES],
    p: usize,
    out: &mut [c64; MAX_PATCHES * MAX_PATCHES],
    scale: f64,
) {
    let mut e = [ZERO; MAX_PATCHES];
    let mut x = [ZERO; MAX_PATCHES];
    for j in 0..p {
        e.iter_mut().for_each(|z| *z = ZERO);
        e[j] = c64::new(-1.0, 0.0);
        if solve_shifted(a, mu, p, &e, &mut x, scale).is_err() {
            x.iter_mut().for_each(|z| *z = ZERO);
        }
        for i in 0..p {
            out[i * MAX_PATCHES + j] = x[i];
        }
    }
}

/// Lower Cholesky factor of `A + diag mu`; `Err(relative pivot)` if a pivot is
/// below `1e-12 * scale`.
fn cholesky(
    a: &[c64; MAX_PATCHES * MAX_PATCHES],
    mu: &[f64; MAX_PATCHES],
    p: usize,
    l: &mut [c64; MAX_PATCHES * MAX_PATCHES],
    scale: f64,
) -> Result<(), f64> {
    for j in 0..p {
        let mut d = a[j * MAX_PATCHES + j].re + mu[j];
        for k in 0..j {
            d -= l[j * MAX_PATCHES + k].norm_sqr();
        }
        if !(d > 1e-12 * scale) {
            return Err((d / scale).max(0.0));
        }
        let dj = d.sqrt();
        l[j * MAX_PATCHES + j] = c64::new(dj, 0.0);
        for i in (j + 1)..p {
            let mut s = a[i * MAX_PATCHES + j];
            for k in 0..j {
                s -= l[i * MAX_PATCHES + k] * l[j * MAX_PATCHES + k].conj();
            }
            l[i * MAX_PATCHES + j] = s / dj;
        }
    }
    Ok(())
}

/// Solves a small real symmetric positive definite system (Gaussian elimination
/// with partial pivoting), `None` if singular.
fn solve_real(
    h: &[f64; MAX_PATCHES * MAX_PATCHES],
    q: usize,
    rhs: &[f64; MAX_PATCHES],
) -> Option<[f64; MAX_PATCHES]> {
    let mut m = *h;
    let mut y = *rhs;
    for col in 0..q {
        let piv = (col..q).max_by(|&x, &z| {
            m[x * MAX_PATCHES + col]
                .abs()
                .total_cmp(&m[z * MAX_PATCHES + col].abs())
        })?;
        if !(m[piv * MAX_PATCHES + col].abs() > 0.0) {
            return None;
        }
        for c in 0..q {
            m.swap(col * MAX_PATCHES + c, piv * MAX_PATCHES + c);
        }
        y.swap(col, piv);
        for r in (col + 1)..q {
            let f = m[r * MAX_PATCHES + col] / m[col * MAX_PATCHES + col];
            for c in col..q {
                m[r * MAX_PATCHES + c] -= f * m[col * MAX_PATCHES + c];
            }
            y[r] -= f * y[col];
        }
    }
    let mut x = [0.0; MAX_PATCHES];
    for r in (0..q).rev() {
        let mut s = y[r];
        for c in (r + 1)..q {
            s -= m[r * MAX_PATCHES + c] * x[c];
        }
        x[r] = s / m[r * MAX_PATCHES + r];
    }
    x[..q].iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A random PSD form `Q = C^H C` (C: `(n+1+extra) x (n+1)`), deterministic.
    fn form(n: usize, seed: u64) -> Quadratic {
        let mut rng = acld_testkit::Rng::new(seed);
        let mut rnd = || rng.between(-0.5, 0.5);
        let rows = n + 3;
        let c: Vec<c64> = (0..rows * (n + 1))
            .map(|_| c64::new(rnd(), rnd()))
            .collect();
        let mut q = Quadratic::zeros(n);
        for i in 0..=n {
            for j in i..=n {
                let mut t = ZERO;
                for k in 0..rows {
                    t += c[k * (n + 1) + i].conj() * c[k * (n + 1) + j];
                }
                if i == j {
                    t.im = 0.0;
                }
                q.set(i, j, t);
            }
        }
        q
    }

    /// Against a brute force: projected gradient from many starts, long.
    fn reference(q: &Quadratic, r: &[f64]) -> f64 {
        let n = q.n;
        let lmax: f64 = (0..n)
            .map(|i| (0..n).map(|j| q.at(i, j).norm()).sum::<f64>())
            .fold(0.0, f64::max);
        let mut best = f64::INFINITY;
        for start in 0..4 {
            let mut v: Vec<c64> = (0..n)
                .map(|k| c64::from_polar(r[k], start as f64 * 1.3 + k as f64))
                .collect();
            for _ in 0..20000 {
                let g: Vec<c64> = (0..n)
                    .map(|i| (0..n).map(|j| q.at(i, j) * v[j]).sum::<c64>() + q.at(i, n))
                    .collect();
                for k in 0..n {
                    v[k] -= g[k] / lmax;
                    let nrm = v[k].norm();
                    if nrm > r[k] {
                        v[k] *= r[k] / nrm;
                    }
                }
            }
            best = best.min(q.value(&v));
        }
        best
    }

    #[test]
    fn limited_minimum_matches_projected_gradient_and_is_feasible() {
        for n in 1..=4 {
            for seed in 0..6u64 {
                let q = form(n, seed * 31 + n as u64);
                let mut v = [ZERO; MAX_PATCHES];
                let free = q.minimize(None, &mut v).unwrap();
                // Limits at a fraction of the free minimizer's magnitudes: some bind.
                let r: Vec<f64> = (0..n)
                    .map(|k| 0.3 * v[k].norm() + 0.05 * k as f64)
                    .collect();
                let m = q.minimize(Some(&r), &mut v).unwrap();
                for k in 0..n {
                    assert!(
                        v[k].norm() <= r[k] * (1.0 + 1e-12),
                        "n {n}: |V_{k}| = {} > {}",
                        v[k].norm(),
                        r[k]
                    );
                }
                let want = reference(&q, &r);
                assert!(
                    m.value <= want + 1e-9 * want.abs().max(1.0),
                    "n {n} seed {seed}: {} vs {want} ({:?})",
                    m.value,
                    m.method
                );
                assert!(m.value >= free.value - 1e-12 * free.value.abs().max(1.0));
                assert!(
                    (m.value - want).abs() <= 1e-7 * want.abs().max(1.0),
                    "n {n}: {} vs {want}",
                    m.value
                );
            }
        }
    }

    #[test]
    fn polarization_recovers_the_form() {
        let q = form(3, 7);
        // The measure of x = sum_k z_k e_k (columns: unit vectors scaled).
        let cols: Vec<Vec<c64>> = (0..4)
            .map(|k| {
                (0..4)
                    .map(|i| {
                        if i == k {
                            c64::new(10f64.powi(k - 2), 0.0)
                        } else {
                            ZERO
                        }
                    })
                    .collect()
            })
            .collect();
        let mut buf = vec![ZERO; 4];
        let back = Quadratic::from_measure(
            3,
            |k| &cols[k],
            &mut buf,
            |x| {
                let z: Vec<c64> = (0..4).map(|i| x[i]).collect();
                let mut s = 0.0;
                for i in 0..4 {
                    let t: c64 = (0..4).map(|j| q.at(i, j) * z[j]).sum();
                    s += (z[i].conj() * t).re;
                }
                s
            },
        );
        for i in 0..4 {
            for j in 0..4 {
                let s = 10f64.powi(i as i32 - 2) * 10f64.powi(j as i32 - 2);
                let want = q.at(i, j) * s;
                assert!(
                    (back.at(i, j) - want).norm() <= 1e-12 * s.max(1e-300) * 10.0,
                    "{i}{j}"
                );
            }
        }
    }
}
