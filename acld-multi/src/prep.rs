//! Reduction and scaling of a validated [`ControlProblem`] shared by the backends.
//!
//! The voltages are rescaled as `V_k = s_k w_k` with `s_k = Vmax_k` for a
//! limited patch (so the limit reads `|w_k| <= 1`, i.e. `D_k = e_k e_k^T - e_n e_n^T`)
//! and `s_k = sqrt(B_nn / B_kk)` for an unlimited one; both forms are then
//! divided by `tr B` (A and B are ~1e-12 J/V^2 in absolute terms). The loss
//! factor `eta = z^H A z / (2 pi z^H B z)` (Eq. 20) is invariant under both steps.
//! Patches with `Vmax_k = 0` are held at `V_k = 0` and removed. So is a patch whose
//! limit is *negligible*: at `|V_k| <= Vmax_k` it changes `z^H A z` and `z^H B z` by
//! less than [`NEGLIGIBLE`] of their passive values, below what double precision
//! resolves (a limit of 1e-300 V; or 1 mV on a patch that barely couples). It is
//! held at the limit with the first-order best phase, `V_k = Vmax_k u / |u|`,
//! `u = A_kn - (A_nn / B_nn) B_kn` (the gradient of eta at `V = 0`), so that a tiny
//! limit gives a tiny voltage and the passive loss factor to rounding, never a
//! pencil scaled beyond what floating point holds.

use acld_core::control::{ControlProblem, SolveError, SolveOptions};
use faer::Mat;
use num_complex::Complex64 as c64;

/// A limited patch is negligible when its largest possible change of `z^H M z`
/// (`2 Vmax |M_kn| + Vmax^2 |M_kk|`) is below this fraction of `|M_nn|` for `M = A, B`.
pub(crate) const NEGLIGIBLE: f64 = f64::EPSILON / 16.0;

/// A validated, reduced and scaled problem in the variables `w = [w_1 .. w_m, 1]`.
pub(crate) struct Prepared {
    /// Patch count of the original problem.
    pub n: usize,
    /// Original index of each kept patch (`Vmax > 0`).
    pub keep: Vec<usize>,
    /// `V_keep[i] = scale[i] * w[i]`.
    pub scale: Vec<f64>,
    /// Whether kept patch `i` has the limit `|w_i| <= 1`.
    pub limited: Vec<bool>,
    /// Scaled dissipation form, `(m+1) x (m+1)`.
    pub a: Mat<c64>,
    /// Scaled reference form, `tr b = 1`.
    pub b: Mat<c64>,
    /// Removed patches held at a fixed nonzero voltage (negligible limits).
    pub fixed: Vec<(usize, c64)>,
}

/// Whether the limit `vmax` of patch `k` is negligible (module docs).
pub(crate) fn is_negligible(problem: &ControlProblem, k: usize, vmax: f64) -> bool {
    negligible_voltage(problem, k, vmax).is_some()
}

/// The voltage of patch `k` with a negligible limit `vmax`, or `None` where the
/// limit is not negligible (module docs).
fn negligible_voltage(problem: &ControlProblem, k: usize, vmax: f64) -> Option<c64> {
    let (a, b) = (&problem.dissipation, &problem.reference);
    let n = a.nrows() - 1;
    let small = |m: &Mat<c64>| {
        let change = 2.0 * vmax * m[(k, n)].norm() + vmax * vmax * m[(k, k)].norm();
        change <= NEGLIGIBLE * m[(n, n)].norm()
    };
    if !(vmax.is_finite() && b[(n, n)].re > 0.0 && small(a) && small(b)) {
        return None;
    }
    let u = a[(k, n)] - b[(k, n)] * (a[(n, n)].re / b[(n, n)].re);
    let phase = if u.norm() > 0.0 {
        u / u.norm()
    } else {
        c64::new(1.0, 0.0)
    };
    // u / |u| may be an ulp longer than 1: keep |V| <= Vmax exactly.
    let mut v = phase * vmax;
    for _ in 0..4 {
        if v.norm() <= vmax {
            break;
        }
        v *= 1.0 - f64::EPSILON;
    }
    Some(v)
}

/// The scale `s_k` of patch `k` (`V_k = s_k w_k`): `Vmax_k` when limited, else
/// `sqrt(B_nn / B_kk)` (1 where a diagonal entry is not positive).
pub(crate) fn patch_scale(problem: &ControlProblem, options: &SolveOptions, k: usize) -> f64 {
    let vmax = options.limit(k);
    if vmax.is_finite() {
        return vmax;
    }
    let b0 = &problem.reference;
    let n = b0.nrows() - 1;
    let (bkk, bnn) = (b0[(k, k)].re, b0[(n, n)].re);
    if bkk > 0.0 && bnn > 0.0 {
        (bnn / bkk).sqrt()
    } else {
        1.0
    }
}

impl Prepared {
    /// Reduces and scales a problem that passed [`acld_core::pencil::validate`].
    pub fn new(problem: &ControlProblem, options: &SolveOptions) -> Result<Self, SolveError> {
        let n = problem.n_patches();
        let (a0, b0) = (&problem.dissipation, &problem.reference);
        let limits: Vec<f64> = (0..n).map(|k| options.limit(k)).collect();
        let fixed: Vec<(usize, c64)> = (0..n)
            .filter(|&k| limits[k] > 0.0)
            .filter_map(|k| negligible_voltage(problem, k, limits[k]).map(|v| (k, v)))
            .collect();
        let keep: Vec<usize> = (0..n)
            .filter(|&k| limits[k] > 0.0 && !fixed.iter().any(|&(j, _)| j == k))
            .collect();
        let m = keep.len();
        let idx: Vec<usize> = keep.iter().copied().chain(std::iter::once(n)).collect();
        let mut s: Vec<f64> = keep
            .iter()
            .map(|&k| patch_scale(problem, options, k))
            .collect();
        s.push(1.0);
        let limited: Vec<bool> = keep.iter().map(|&k| limits[k].is_finite()).collect();
        let mut a = Mat::from_fn(m + 1, m + 1, |i, j| a0[(idx[i], idx[j])] * (s[i] * s[j]));
        let mut b = Mat::from_fn(m + 1, m + 1, |i, j| b0[(idx[i], idx[j])] * (s[i] * s[j]));
        let tr: f64 = (0..=m).map(|i| b[(i, i)].re).sum();
        if !(tr > 0.0) {
            return Err(SolveError::Unbounded { min_eig: 0.0 });
        }
        for i in 0..=m {
            for j in 0..=m {
                a[(i, j)] /= tr;
                b[(i, j)] /= tr;
            }
        }
        s.pop();
        Ok(Self {
            n,
            keep,
            scale: s,
            limited,
            a,
            b,
            fixed,
        })
    }

    /// Number of kept patches `m`.
    pub fn m(&self) -> usize {
        self.keep.len()
    }

    /// Whether any kept patch is limited.
    pub fn any_limit(&self) -> bool {
        self.limited.iter().any(|&l| l)
    }

    /// Indices (into the kept patches) of the limited ones.
    pub fn limited_indices(&self) -> Vec<usize> {
        (0..self.m()).filter(|&i| self.limited[i]).collect()
    }

    /// Scaled voltages `w` from a vector `z` of length `m+1` (`w = z[..m] / z[m]`),
    /// with each limited `|w_k|` clipped to 1.
    pub fn w_of_z(&self, z: &[c64]) -> Vec<c64> {
        let zn = z[self.m()];
        (0..self.m())
            .map(|i| {
                let w = z[i] / zn;
                if self.limited[i] && w.norm() > 1.0 {
                    w / w.norm()
                } else {
                    w
                }
            })
            .collect()
    }

    /// Original voltages (V), zero for removed patches.
    pub fn voltages(&self, w: &[c64]) -> Vec<c64> {
        let mut v = vec![c64::new(0.0, 0.0); self.n];
        for &(k, vk) in &self.fixed {
            v[k] = vk;
        }
        for (i, &k) in self.keep.iter().enumerate() {
            v[k] = w[i] * self.scale[i];
        }
        v
    }
}
