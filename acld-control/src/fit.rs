//! A stable, proper, real rational `H(s)` fitted to samples `H(j omega_i)`: vector
//! fitting (Gustavsen and Semlyen's pole relocation, unstable poles flipped to the left
//! half-plane at each step) or the convex fit with the starting poles held fixed (a
//! linear least-squares problem in the residues). Both in the real formulation: a
//! complex pole stands for its conjugate pair, so `H` is real-rational and has a
//! time-domain realization.
//!
//! Frequencies are normalized by `omega_0`, the geometric mean of the samples' range,
//! and each sample is weighted by `1 / |H_i|`: the fit is in relative error.

use crate::error::{ControlError, Result};
use faer::linalg::solvers::SolveLstsq;
use faer::Mat;
use num_complex::Complex64 as c64;
use serde::Serialize;

/// How to fit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FitMethod {
    /// Vector fitting: poles relocated (and flipped into the left half-plane).
    VectorFitting,
    /// The starting poles held fixed; the residues by linear least squares (convex).
    FixedPoles,
}

impl FitMethod {
    /// The command-line name.
    pub fn cli_name(&self) -> &'static str {
        match self {
            FitMethod::VectorFitting => "vector-fitting",
            FitMethod::FixedPoles => "fixed-poles",
        }
    }
}

/// `H(s) = d + sum_n r_n / (s - p_n)`, each complex pole with its conjugate (listed
/// once, `Im p > 0`) and residue.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PoleResidue {
    /// Poles (rad/s): real ones, and one of each conjugate pair (`Im > 0`).
    pub poles: Vec<c64>,
    /// The residue of each listed pole (real for a real pole).
    pub residues: Vec<c64>,
    /// The direct term.
    pub direct: f64,
}

/// `H(s) = gain prod(s - zeros) / prod(s - poles)`, every conjugate listed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ZerosPolesGain {
    /// Zeros (rad/s).
    pub zeros: Vec<c64>,
    /// Poles (rad/s).
    pub poles: Vec<c64>,
    /// Gain.
    pub gain: f64,
}

impl ZerosPolesGain {
    /// `H(s)`.
    pub fn at(&self, s: c64) -> c64 {
        let num: c64 = self.zeros.iter().map(|z| s - z).product();
        let den: c64 = self.poles.iter().map(|p| s - p).product();
        num / den * self.gain
    }
    /// Every pole in the open left half-plane and no more zeros than poles.
    pub fn is_stable_proper(&self) -> bool {
        self.poles.iter().all(|p| p.re < 0.0) && self.zeros.len() <= self.poles.len()
    }
}

impl PoleResidue {
    /// The order (poles, conjugates counted).
    pub fn order(&self) -> usize {
        self.poles
            .iter()
            .map(|p| if p.im > 0.0 { 2 } else { 1 })
            .sum()
    }

    /// `H(s)`.
    pub fn at(&self, s: c64) -> c64 {
        let mut h = c64::new(self.direct, 0.0);
        for (p, r) in self.poles.iter().zip(&self.residues) {
            h += r / (s - p);
            if p.im > 0.0 {
                h += r.conj() / (s - p.conj());
            }
        }
        h
    }

    /// Zeros, poles and gain: the numerator `d prod(s - p) + sum_n r_n prod_{m != n}
    /// (s - p_m)` (in `s / omega0`), its leading coefficients below `1e-10` of the
    /// largest dropped, its roots by the companion matrix.
    pub fn to_zpk(&self, omega0: f64) -> Result<ZerosPolesGain> {
        let all: Vec<(c64, c64)> = self
            .poles
            .iter()
            .zip(&self.residues)
            .flat_map(|(&p, &r)| {
                let mut v = vec![(p / omega0, r / omega0)];
                if p.im > 0.0 {
                    v.push((p.conj() / omega0, r.conj() / omega0));
                }
                v
            })
            .collect();
        let n = all.len();
        // Polynomials as coefficient vectors, lowest power first.
        let mul = |a: &[c64], root: c64| -> Vec<c64> {
            let mut out = vec![c64::new(0.0, 0.0); a.len() + 1];
            for (i, &c) in a.iter().enumerate() {
                out[i + 1] += c;
                out[i] -= c * root;
            }
            out
        };
        let mut num = vec![c64::new(0.0, 0.0); n + 1];
        let mut den = vec![c64::new(1.0, 0.0)];
        for &(p, _) in &all {
            den = mul(&den, p);
        }
        for (i, c) in den.iter().enumerate() {
            num[i] += c * self.direct;
        }
        for j in 0..n {
            let mut part = vec![all[j].1];
            for (m, &(p, _)) in all.iter().enumerate() {
                if m != j {
                    part = mul(&part, p);
                }
            }
            for (i, c) in part.iter().enumerate() {
                num[i] += c;
            }
        }
        let big = num.iter().map(|c| c.norm()).fold(0.0, f64::max);
        if big == 0.0 {
            return Err(ControlError::Numerical {
                what: "the fitted controller is zero".into(),
            });
        }
        while num.len() > 1 && num.last().is_some_and(|c| c.norm() < 1e-10 * big) {
            num.pop();
        }
        let deg = num.len() - 1;
        let lead = num[deg];
        let zeros_n: Vec<c64> = if deg == 0 {
            Vec::new()
        } else {
            let comp = Mat::from_fn(deg, deg, |i, j| {
                if i == 0 {
                    -num[deg - 1 - j] / lead
                } else if i == j + 1 {
                    c64::new(1.0, 0.0)
                } else {
                    c64::new(0.0, 0.0)
                }
            });
            comp.eigenvalues().map_err(|_| ControlError::Numerical {
                what: "the roots of the fitted controller's numerator (companion matrix)".into(),
            })?
        };
        let zeros: Vec<c64> = conjugate_clean(zeros_n.iter().map(|z| z * omega0).collect());
        let poles: Vec<c64> = all.iter().map(|(p, _)| p * omega0).collect();
        Ok(ZerosPolesGain {
            zeros,
            poles,
            gain: lead.re * omega0.powi(n as i32 - deg as i32),
        })
    }
}

/// Roots of a real polynomial found in complex arithmetic: imaginary parts below
/// `1e-9 |z|` set to zero, the others made exact conjugate pairs.
fn conjugate_clean(mut z: Vec<c64>) -> Vec<c64> {
    for x in z.iter_mut() {
        if x.im.abs() <= 1e-9 * x.norm() {
            x.im = 0.0;
        }
    }
    let mut pos: Vec<c64> = z.iter().filter(|x| x.im > 0.0).cloned().collect();
    pos.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    let mut out: Vec<c64> = z.iter().filter(|x| x.im == 0.0).cloned().collect();
    out.sort_by(|a, b| a.re.total_cmp(&b.re));
    for p in pos {
        out.push(p);
        out.push(p.conj());
    }
    out
}

/// A fit and its error.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Fit {
    /// How it was fitted.
    pub method: FitMethod,
    /// The rational function.
    pub model: PoleResidue,
    /// `omega_0` of the normalization (rad/s).
    pub omega0: f64,
    /// `sqrt(mean |H_fit / H - 1|^2)` over the samples.
    pub rms_relative_error: f64,
    /// `max |H_fit / H - 1|`.
    pub max_relative_error: f64,
    /// Pole relocations done (0 for fixed poles).
    pub iterations: usize,
}

/// Starting poles for order `n`: `n / 2` lightly damped pairs (`-0.01 b + j b`),
/// `b` log-spaced over the samples' range, and one real pole at `-omega_lo` for odd `n`.
pub fn starting_poles(n: usize, omega_lo: f64, omega_hi: f64) -> Vec<c64> {
    let pairs = n / 2;
    let mut p = Vec::new();
    if n % 2 == 1 {
        p.push(c64::new(-omega_lo, 0.0));
    }
    for i in 0..pairs {
        let t = if pairs == 1 {
            0.5
        } else {
            i as f64 / (pairs - 1) as f64
        };
        let b = omega_lo * (omega_hi / omega_lo).powf(t);
        p.push(c64::new(-0.01 * b, b));
    }
    p
}

/// The real basis functions at `s` of the listed poles, into `out`.
fn basis(poles: &[c64], s: c64, out: &mut Vec<c64>) {
    out.clear();
    for &p in poles {
        if p.im > 0.0 {
            let a = 1.0 / (s - p);
            let b = 1.0 / (s - p.conj());
            out.push(a + b);
            out.push(c64::new(0.0, 1.0) * (a - b));
        } else {
            out.push(1.0 / (s - p));
        }
    }
}

/// Weighted linear least squares over the real and imaginary parts, with the columns
/// scaled to unit norm.
fn lstsq(rows: Vec<Vec<f64>>, rhs: Vec<f64>) -> Result<Vec<f64>> {
    let m = rows.len();
    let n = rows.first().map_or(0, |r| r.len());
    let a = Mat::from_fn(m, n, |i, j| rows[i][j]);
    let scale: Vec<f64> = (0..n)
        .map(|j| {
            let s = (0..m).map(|i| a[(i, j)] * a[(i, j)]).sum::<f64>().sqrt();
            if s > 0.0 {
                s
            } else {
                1.0
            }
        })
        .collect();
    let a = Mat::from_fn(m, n, |i, j| a[(i, j)] / scale[j]);
    let b = Mat::from_fn(m, 1, |i, _| rhs[i]);
    let x = a.qr().solve_lstsq(&b);
    let out: Vec<f64> = (0..n).map(|j| x[(j, 0)] / scale[j]).collect();
    if out.iter().all(|v| v.is_finite()) {
        Ok(out)
    } else {
        Err(ControlError::Numerical {
            what: "the least-squares problem of the rational fit is singular (too high an order for the samples?)".into(),
        })
    }
}

/// Residues and direct term for fixed (normalized) poles.
fn residues(poles: &[c64], s: &[c64], h: &[c64], w: &[f64]) -> Result<(Vec<c64>, f64)> {
    let mut phi = Vec::new();
    let mut rows = Vec::with_capacity(2 * s.len());
    let mut rhs = Vec::with_capacity(2 * s.len());
    for i in 0..s.len() {
        basis(poles, s[i], &mut phi);
        let mut re: Vec<f64> = phi.iter().map(|f| w[i] * f.re).collect();
        let mut im: Vec<f64> = phi.iter().map(|f| w[i] * f.im).collect();
        re.push(w[i]);
        im.push(0.0);
        rows.push(re);
        rows.push(im);
        rhs.push(w[i] * h[i].re);
        rhs.push(w[i] * h[i].im);
    }
    let x = lstsq(rows, rhs)?;
    Ok((unpack(poles, &x), x[x.len() - 1]))
}

fn unpack(poles: &[c64], x: &[f64]) -> Vec<c64> {
    let mut r = Vec::with_capacity(poles.len());
    let mut j = 0;
    for p in poles {
        if p.im > 0.0 {
            r.push(c64::new(x[j], x[j + 1]));
            j += 2;
        } else {
            r.push(c64::new(x[j], 0.0));
            j += 1;
        }
    }
    r
}

/// One relocation: the zeros of `sigma(s) = 1 + sum c_n phi_n(s)` from the linear
/// problem `sum r_n phi_n + d - H sum c_n phi_n = H`, as the eigenvalues of
/// `A - b c^T` in the real block form; unstable ones flipped.
fn relocate(poles: &[c64], s: &[c64], h: &[c64], w: &[f64]) -> Result<Vec<c64>> {
    let n = poles.iter().map(|p| if p.im > 0.0 { 2 } else { 1 }).sum();
    let mut phi = Vec::new();
    let mut rows = Vec::with_capacity(2 * s.len());
    let mut rhs = Vec::with_capacity(2 * s.len());
    for i in 0..s.len() {
        basis(poles, s[i], &mut phi);
        let mut re = Vec::with_capacity(2 * n + 1);
        let mut im = Vec::with_capacity(2 * n + 1);
        for f in &phi {
            re.push(w[i] * f.re);
            im.push(w[i] * f.im);
        }
        re.push(w[i]);
        im.push(0.0);
        for f in &phi {
            let g = -h[i] * f * w[i];
            re.push(g.re);
            im.push(g.im);
        }
        rows.push(re);
        rows.push(im);
        rhs.push(w[i] * h[i].re);
        rhs.push(w[i] * h[i].im);
    }
    let x = lstsq(rows, rhs)?;
    let c = &x[n + 1..];
    let (mut a, b) = block_form(poles, n);
    for i in 0..n {
        for k in 0..n {
            a[(i, k)] -= b[i] * c[k];
        }
    }
    let ev = a.eigenvalues().map_err(|_| ControlError::Numerical {
        what: "the relocated poles of the vector fit (eigenvalues)".into(),
    })?;
    let mut out: Vec<c64> = Vec::new();
    for z in ev {
        let tiny = 1e-10 * z.norm().max(1e-300);
        let z = c64::new(-z.re.abs().max(1e-8 * z.norm()), z.im);
        if z.im > tiny {
            out.push(z);
        } else if z.im.abs() <= tiny {
            out.push(c64::new(z.re, 0.0));
        }
    }
    // A near-real pair split by round-off into one complex pole: keep the count right.
    let got: usize = out.iter().map(|p| if p.im > 0.0 { 2 } else { 1 }).sum();
    if got != n {
        return Err(ControlError::Numerical {
            what: format!("vector fitting: {got} relocated poles for order {n}"),
        });
    }
    Ok(out)
}

/// Fits order `order` (1 to 40) to the samples `(omega_i, H_i)` (rad/s, all
/// `H_i != 0`, at least `order + 1` of them).
pub fn fit(samples: &[(f64, c64)], order: usize, method: FitMethod) -> Result<Fit> {
    if !(1..=40).contains(&order) {
        return Err(ControlError::Invalid {
            field: "--order".into(),
            value: order.to_string(),
            allowed: "an order from 1 to 40".into(),
        });
    }
    if samples.len() < order + 1 {
        return Err(ControlError::Invalid {
            field: "--points".into(),
            value: samples.len().to_string(),
            allowed: format!("at least order + 1 = {} samples", order + 1),
        });
    }
    if samples
        .iter()
        .any(|(w, h)| !(w.is_finite() && *w > 0.0 && h.norm().is_finite() && h.norm() > 0.0))
    {
        return Err(ControlError::Numerical {
            what: "a sample of the transfer function to fit is zero, infinite or NaN (the sensor sees nothing there?)".into(),
        });
    }
    let lo = samples.iter().map(|s| s.0).fold(f64::INFINITY, f64::min);
    let hi = samples.iter().map(|s| s.0).fold(0.0, f64::max);
    let omega0 = (lo * hi).sqrt();
    let s: Vec<c64> = samples
        .iter()
        .map(|(w, _)| c64::new(0.0, w / omega0))
        .collect();
    let h: Vec<c64> = samples.iter().map(|s| s.1).collect();
    let w: Vec<f64> = h.iter().map(|x| 1.0 / x.norm()).collect();
    let mut poles = starting_poles(order, lo / omega0, hi / omega0);
    poles.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    let mut iterations = 0;
    if method == FitMethod::VectorFitting {
        for _ in 0..30 {
            let mut next = relocate(&poles, &s, &h, &w)?;
            next.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
            iterations += 1;
            let change = next
                .iter()
                .zip(&poles)
                .map(|(a, b)| (a - b).norm() / b.norm())
                .fold(0.0, f64::max);
            poles = next;
            // Sorted pole sets compared: a small change means converged.
            if change < 1e-10 {
                break;
            }
        }
    }
    let (res, d) = residues(&poles, &s, &h, &w)?;
    let model = PoleResidue {
        poles: poles.iter().map(|p| p * omega0).collect(),
        residues: res.iter().map(|r| r * omega0).collect(),
        direct: d,
    };
    let (mut sum, mut max) = (0.0f64, 0.0f64);
    for (wi, hi) in samples {
        let e = (model.at(c64::new(0.0, *wi)) / hi - 1.0).norm();
        sum += e * e;
        max = max.max(e);
    }
    Ok(Fit {
        method,
        model,
        omega0,
        rms_relative_error: (sum / samples.len() as f64).sqrt(),
        max_relative_error: max,
        iterations,
    })
}

/// The state space `(A_c, b_c, c_c, d)` of `H`, real block form: a pair `a + j b`
/// with residue `c1 + j c2` is `A = [[a, b], [-b, a]]`, `b = [2, 0]`, `c = [c1, c2]`.
pub fn realize(h: &PoleResidue) -> (Mat<f64>, Vec<f64>, Vec<f64>, f64) {
    let n = h.order();
    let (a, b) = block_form(&h.poles, n);
    let mut c = vec![0.0; n];
    let mut j = 0;
    for (p, r) in h.poles.iter().zip(&h.residues) {
        c[j] = r.re;
        if p.im > 0.0 {
            c[j + 1] = r.im;
            j += 2;
        } else {
            j += 1;
        }
    }
    (a, b, c, h.direct)
}

/// `A` and `b` of the real block form of `poles` (order `n`): a pair `a + j b`
/// (given by its upper member) is `[[a, b], [-b, a]]` with `b = [2, 0]`, a real
/// pole `a` is `[a]` with `b = [1]`.
fn block_form(poles: &[c64], n: usize) -> (Mat<f64>, Vec<f64>) {
    let mut a = Mat::<f64>::zeros(n, n);
    let mut b = vec![0.0; n];
    let mut j = 0;
    for p in poles {
        if p.im > 0.0 {
            a[(j, j)] = p.re;
            a[(j, j + 1)] = p.im;
            a[(j + 1, j)] = -p.im;
            a[(j + 1, j + 1)] = p.re;
            b[j] = 2.0;
            j += 2;
        } else {
            a[(j, j)] = p.re;
            b[j] = 1.0;
            j += 1;
        }
    }
    (a, b)
}

/// The closed-loop eigenvalues of the realized plant of `cl` (its sensor rows, read
/// as displacement-type outputs `y_k = c_k^T q`) with `V_k = -H_k y_k`, each `H_k` by
/// [`realize`]: `[A - B_u D C, -B_u C_c; B_c C, A_c]`. An independent check of the
/// Nyquist verdict of a rational controller.
pub fn closed_loop_eigenvalues(
    cl: &crate::analysis::ClosedLoop,
    controllers: &[PoleResidue],
) -> Result<Vec<c64>> {
    let real = &cl.realization;
    let ns = real.n_states();
    let np = controllers.len();
    if np != real.b_u.ncols() {
        return Err(ControlError::Invalid {
            field: "controllers".into(),
            value: np.to_string(),
            allowed: format!("one per patch ({})", real.b_u.ncols()),
        });
    }
    let parts: Vec<_> = controllers.iter().map(realize).collect();
    let total = ns + parts.iter().map(|p| p.1.len()).sum::<usize>();
    let rows: Vec<Vec<f64>> = cl
        .sensor_rows()
        .iter()
        .map(|c| real.displacement_row(c))
        .collect();
    let mut m = Mat::<f64>::zeros(total, total);
    for j in 0..ns {
        for i in 0..ns {
            m[(i, j)] = real.a[(i, j)];
        }
    }
    let mut off = ns;
    for (k, (ac, bc, cc, d)) in parts.iter().enumerate() {
        let nc = bc.len();
        let y = &rows[k];
        for i in 0..ns {
            let bu = real.b_u[(i, k)];
            if bu != 0.0 {
                for j in 0..ns {
                    m[(i, j)] -= bu * d * y[j];
                }
                for (j, c) in cc.iter().enumerate() {
                    m[(i, off + j)] -= bu * c;
                }
            }
        }
        for r in 0..nc {
            for j in 0..ns {
                m[(off + r, j)] = bc[r] * y[j];
            }
            for c in 0..nc {
                m[(off + r, off + c)] = ac[(r, c)];
            }
        }
        off += nc;
    }
    m.eigenvalues().map_err(|_| ControlError::Numerical {
        what: "eigenvalues of the closed loop with the rational controller".into(),
    })
}
