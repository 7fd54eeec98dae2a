//! The far field of the finite elements (Eq. 25): the transforms
//! `F(kappa) = int_0^1 w(a xi) e^{j kappa xi} dxi` of `w` and of its shape functions,
//! in closed form per element. On an element `w` is a polynomial in the local
//! coordinate `s in [0, 1]` (the Hermite cubics and the bubbles up to
//! [`MAX_ORDER`]), so its integral against `e^{j theta s}` is a combination of the
//! moments `int_0^1 s^p e^{j theta s} ds` ([`moments`]): a fixed cost per element
//! at any wavenumber, where a Gauss sum needs points in proportion to `kappa`.

use super::{FiniteElements, MAX_ORDER};
use crate::acoustics::Radiator;
use crate::c64;
use crate::quadrature::GaussLegendre;

/// `|theta|` below which [`moments`] sums the Taylor series. Measured
/// (`moment_switch_measured` below: both branches against compensated Gauss sums,
/// the Hermite cubics' transforms in units of `int |N_r|`): the recursion's error
/// grows as `p! / |theta|^p` below the degree, the series' as `e^{|theta|}`; at
/// degree 3 the two cross near 2 (both near 2e-15).
const SERIES_BELOW: f64 = 2.0;

/// The moments `mu_p = int_0^1 s^p e^{j theta s} ds`, `p = 0..=3`, and
/// `e^{j theta}`: by their Taylor series below [`SERIES_BELOW`] (to terms below
/// 1e-18), else by the forward recursion `mu_p = (e^{j theta} - p mu_{p-1}) / (j theta)`,
/// which amplifies the round-off by `p! / |theta|^p` (small above the switch).
/// (The bubbles go through [`legendre_transforms`]: in monomials their
/// coefficients reach 1e4 and cost 1e-11 at order 8.)
pub(super) fn moments(theta: f64) -> ([c64; 4], c64) {
    moments_by(theta, theta.abs() < SERIES_BELOW)
}

/// `L_n = int_0^1 P_n(2 s - 1) e^{j theta s} ds = e^{j theta/2} j^n j_n(theta/2)`,
/// `n = 0..=degree`, with `j_n` the spherical Bessel functions: by the upward
/// recurrence `j_{n+1} = (2n+1)/z j_n - j_{n-1}` for `n < |z|` (where it is
/// stable) and the power series `j_n(z) = z^n/(2n+1)!! sum_k (-z^2/2)^k / (k!
/// (2n+3)(2n+5)..(2n+2k+1))` for `n >= |z|` (decreasing terms, no cancellation).
fn legendre_transforms(theta: f64, degree: usize) -> [c64; MAX_ORDER + 1] {
    let z = 0.5 * theta.abs();
    let mut jn = [0.0; MAX_ORDER + 1];
    let (sin, cos) = z.sin_cos();
    let up = if z >= 1.0 {
        // j_n for n < z (n <= degree) by the upward recurrence.
        jn[0] = sin / z;
        let last = (z.ceil() as usize - 1).min(degree);
        if last >= 1 {
            jn[1] = sin / (z * z) - cos / z;
        }
        for n in 1..last {
            jn[n + 1] = (2 * n + 1) as f64 / z * jn[n] - jn[n - 1];
        }
        last + 1
    } else {
        0
    };
    let z2 = -0.5 * z * z;
    let mut lead = 1.0; // z^n / (2n+1)!!
    for (n, j) in jn.iter_mut().enumerate().take(degree + 1) {
        if n > 0 {
            lead *= z / (2 * n + 1) as f64;
        }
        if n < up {
            continue;
        }
        let (mut sum, mut term) = (1.0, 1.0);
        for k in 1..60 {
            term *= z2 / (k as f64 * (2 * n + 2 * k + 1) as f64);
            sum += term;
            if term.abs() < 1e-17 * sum.abs() {
                break;
            }
        }
        *j = lead * sum;
    }
    let half = c64::new(cos, if theta < 0.0 { -sin } else { sin });
    let mut out = [c64::new(0.0, 0.0); MAX_ORDER + 1];
    // j^n, and j_n(-z) = (-1)^n j_n(z): (j sign)^n.
    let step = c64::new(0.0, theta.signum());
    let mut jpow = c64::new(1.0, 0.0);
    for (o, j) in out.iter_mut().zip(&jn).take(degree + 1) {
        *o = half * jpow * *j;
        jpow *= step;
    }
    out
}

/// [`moments`] by the series (`series`) or the recursion.
fn moments_by(theta: f64, series: bool) -> ([c64; 4], c64) {
    let e = c64::from_polar(1.0, theta);
    let mut mu = [c64::new(0.0, 0.0); 4];
    let m = &mut mu;
    if series {
        // Terms (j theta)^n / n! / (n + p + 1), to below 1e-18 (at most 24 for |theta| < 2).
        const INV: [f64; 80] = {
            let mut t = [0.0; 80];
            let mut k = 1;
            while k < 80 {
                t[k] = 1.0 / k as f64;
                k += 1;
            }
            t
        };
        let jt = c64::new(0.0, theta);
        let mut t = c64::new(1.0, 0.0);
        for n in 0..64 {
            for (p, v) in m.iter_mut().enumerate() {
                *v += t * INV[n + p + 1];
            }
            t *= jt * INV[n + 1];
            if t.norm_sqr() < 1e-36 {
                break;
            }
        }
    } else {
        let inv = c64::new(0.0, -1.0 / theta);
        m[0] = (e - 1.0) * inv;
        for p in 1..m.len() {
            m[p] = (e - p as f64 * m[p - 1]) * inv;
        }
    }
    (mu, e)
}

/// `t[j] = int_0^1 psi_j(s) e^{j theta s} ds`, `j = 4..=order`, of the bubbles of
/// [`super::shapes`] from the Legendre transforms `l` ([`legendre_transforms`]):
/// `psi_j = ((P_j - P_{j-2}) / (2j-1) - (P_{j-2} - P_{j-4}) / (2j-5)) / (2j-3)`.
fn bubble_transforms(l: &[c64; MAX_ORDER + 1], order: usize, t: &mut [c64; MAX_ORDER + 1]) {
    for j in 4..=order {
        let (a, b, c) = ((2 * j - 1) as f64, (2 * j - 5) as f64, (2 * j - 3) as f64);
        t[j] = ((l[j] - l[j - 2]) / a - (l[j - 2] - l[j - 4]) / b) / c;
    }
}

impl FiniteElements {
    /// `t[r] = int_0^1 N_r(s) e^{j kappa len s} ds` for the local `w` functions of
    /// an element `len` long (xi): the four Hermite cubics (slopes scaled as in
    /// the matrices), then the bubbles.
    fn local_transforms(&self, len: f64, kappa: f64, t: &mut [c64; MAX_ORDER + 1]) {
        let theta = kappa * len;
        let (mu, _) = moments(theta);
        let hs = self.layout.beam().length * len / self.slope_scale;
        t[0] = mu[0] - 3.0 * mu[2] + 2.0 * mu[3];
        t[1] = hs * (mu[1] - 2.0 * mu[2] + mu[3]);
        t[2] = 3.0 * mu[2] - 2.0 * mu[3];
        t[3] = hs * (mu[3] - mu[2]);
        if self.order > 3 {
            bubble_transforms(&legendre_transforms(theta, self.order), self.order, t);
        }
    }

    /// Calls `each(element, len * e^{j kappa xi0} t)` per element with its local
    /// transforms `t` ([`FiniteElements::local_transforms`]), so that the element's
    /// share of `int_0^1 N_d(a xi) e^{j kappa xi} dxi` is `len e^{j kappa xi0} t[r]`.
    /// The transforms are computed once per run of equal lengths (to 1e-14
    /// relative: the uniform elements of a mesh segment differ by the node
    /// round-off). Using a neighbour's length stretches the element by `delta`
    /// with its left end's phase exact, which moves `t` by `delta / len` of
    /// `int |N_r|` at any `kappa` (`d mu_p / d theta = j mu_{p+1}`, of size
    /// `min(1, 1/theta)`); the phase per element from its own left end (a product
    /// of steps would drift by `kappa` times the node round-off).
    fn for_each_element(
        &self,
        kappa: f64,
        mut each: impl FnMut(&super::Element, c64, &[c64; MAX_ORDER + 1]),
    ) {
        let mut cached = f64::NAN;
        let mut t = [c64::new(0.0, 0.0); MAX_ORDER + 1];
        for el in &self.elements {
            let len = el.xi1 - el.xi0;
            if cached.is_nan() || (len - cached).abs() > 1e-14 * len {
                self.local_transforms(len, kappa, &mut t);
                cached = len;
            }
            let phase = c64::from_polar(len, kappa * el.xi0);
            match el.basis.as_ref().and_then(|b| b.rigid) {
                None => each(el, phase, &t),
                // A sliver: its anchored end's functions are 1 and (x - x_a) / l.
                Some(anchor) => {
                    let (mu, _) = moments(kappa * len);
                    let hs = self.layout.beam().length * len / self.slope_scale;
                    let mut r = t;
                    let (at, x) = match anchor {
                        super::Anchor::Left => (0, hs * mu[1]),
                        super::Anchor::Right => (2, hs * (mu[1] - mu[0])),
                    };
                    (r[at], r[at + 1]) = (mu[0], x);
                    each(el, phase, &r)
                }
            }
        }
    }

    /// `int_0^1 w(a xi) e^{j kappa xi} dxi` (m) by Gauss sums per element, 8 points
    /// per 2 rad of the exponential: the straightforward form, which the tests
    /// compare the closed forms ([`FiniteElements::transform_pair`],
    /// [`FiniteElements::fourier_row`]) with. Its cost grows with `kappa`.
    pub fn transform(&self, q: &[c64], kappa: f64) -> c64 {
        let a = self.layout.beam().length;
        let mut s = c64::new(0.0, 0.0);
        let g = GaussLegendre::new(8);
        for el in &self.elements {
            let len = el.xi1 - el.xi0;
            let h = a * len;
            let panels = (kappa.abs() * len / 2.0).ceil().max(1.0) as usize;
            for pnl in 0..panels {
                let (s0, s1) = (pnl as f64 / panels as f64, (pnl + 1) as f64 / panels as f64);
                for (&t, &wt) in g.nodes.iter().zip(&g.weights) {
                    let sg = s0 + (s1 - s0) * 0.5 * (t + 1.0);
                    let (sh, _) = super::element_shapes(self.order, el, sg, h, self.slope_scale);
                    let wv = Self::w_at(el, &sh.w[0], q);
                    let xi = el.xi0 + len * sg;
                    s += wv * c64::from_polar(0.5 * wt * (s1 - s0) * len, kappa * xi);
                }
            }
        }
        s
    }

    /// `(F(kappa), F(-kappa))`, `F(kappa) = int_0^1 w(a xi) e^{j kappa xi} dxi` (m),
    /// in closed form per element ([`FiniteElements::for_each_element`]); the cost
    /// does not depend on `kappa`. No allocation.
    pub fn transform_pair(&self, q: &[c64], kappa: f64) -> (c64, c64) {
        let zero = c64::new(0.0, 0.0);
        let (mut plus, mut minus) = (zero, zero);
        self.for_each_element(kappa, |el, phase, t| {
            // With P = sum Re(t_r) q_r and Q = sum Im(t_r) q_r: sum t_r q_r = P + jQ,
            // sum conj(t_r) q_r = P - jQ (the shape functions are real).
            let (mut p, mut im) = (zero, zero);
            if el.basis.is_some() {
                for (r, d, k) in el.w_terms() {
                    p += (k * t[r].re) * q[d];
                    im += (k * t[r].im) * q[d];
                }
            } else {
                for (c, d) in t.iter().zip(&el.w) {
                    if let Some(d) = *d {
                        p += c.re * q[d];
                        im += c.im * q[d];
                    }
                }
                for (c, d) in t[4..].iter().zip(&el.w_bubbles) {
                    p += c.re * q[*d];
                    im += c.im * q[*d];
                }
            }
            let jq = c64::new(-im.im, im.re);
            plus += phase * (p + jq);
            minus += phase.conj() * (p - jq);
        });
        (plus, minus)
    }

    /// `row[d] = int_0^1 N_d(a xi) e^{j kappa xi} dxi` for every dof `d` (zero for
    /// the axial dofs): the far-field transforms of the shape functions, so that
    /// [`FiniteElements::transform`] is `sum_d q_d row[d]`; in closed form per
    /// element ([`FiniteElements::for_each_element`]), at a cost independent of
    /// `kappa`. No allocation.
    pub fn fourier_row(&self, kappa: f64, row: &mut [c64]) {
        row.fill(c64::new(0.0, 0.0));
        self.for_each_element(kappa, |el, phase, t| {
            if el.basis.is_some() {
                for (r, d, k) in el.w_terms() {
                    row[d] += phase * (k * t[r]);
                }
                return;
            }
            for (c, d) in t.iter().zip(&el.w) {
                if let Some(d) = *d {
                    row[d] += phase * c;
                }
            }
            for (c, d) in t[4..].iter().zip(&el.w_bubbles) {
                row[*d] += phase * c;
            }
        });
    }

    /// The radiator of this beam (its Gauss orders in the angles).
    pub fn radiator(&self) -> &Radiator {
        &self.radiator
    }

    /// Radiated sound power (W) of `q` at `omega` (Eq. 25), through the far-field
    /// transforms of `w` ([`FiniteElements::transform_pair`]).
    pub fn sound_power(&self, omega: f64, q: &[c64]) -> f64 {
        self.radiator
            .sound_power_pairs(omega, |kappa| self.transform_pair(q, kappa))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::{shapes, MAX_ORDER};

    /// `int_0^1 N_r(s) e^{j theta s} ds` of the reference element's local functions
    /// (slopes unscaled, `h = l = 1`) by 64-point Gauss-Legendre on
    /// `4 + |theta|` panels with Kahan-compensated sums, and `int_0^1 |N_r|`.
    fn reference(p: usize, theta: f64) -> ([c64; MAX_ORDER + 1], [f64; MAX_ORDER + 1]) {
        let g = GaussLegendre::new(64);
        let panels = 4 + theta.abs().ceil() as usize;
        let mut sum = [c64::new(0.0, 0.0); MAX_ORDER + 1];
        let mut comp = [c64::new(0.0, 0.0); MAX_ORDER + 1];
        let mut size = [0.0; MAX_ORDER + 1];
        for k in 0..panels {
            let (s0, s1) = (k as f64 / panels as f64, (k + 1) as f64 / panels as f64);
            for (&t, &wt) in g.nodes.iter().zip(&g.weights) {
                let s = s0 + (s1 - s0) * 0.5 * (t + 1.0);
                let w = 0.5 * wt * (s1 - s0);
                let n = shapes(p, s, 1.0, 1.0).w[0];
                let e = c64::from_polar(w, theta * s);
                for r in 0..=p {
                    let y = e * n[r] - comp[r];
                    let t = sum[r] + y;
                    comp[r] = (t - sum[r]) - y;
                    sum[r] = t;
                    size[r] += w * n[r].abs();
                }
            }
        }
        (sum, size)
    }

    /// The element transforms from the moments of one branch, in units of `int |N_r|`.
    fn branch_error(p: usize, theta: f64, series: bool) -> f64 {
        let (mu, _) = moments_by(theta, series);
        let mut t = [c64::new(0.0, 0.0); MAX_ORDER + 1];
        t[0] = mu[0] - 3.0 * mu[2] + 2.0 * mu[3];
        t[1] = mu[1] - 2.0 * mu[2] + mu[3];
        t[2] = 3.0 * mu[2] - 2.0 * mu[3];
        t[3] = mu[3] - mu[2];
        bubble_transforms(&legendre_transforms(theta, p), p, &mut t);
        let (want, size) = reference(p, theta);
        (0..=p)
            .map(|r| (t[r] - want[r]).norm() / size[r])
            .fold(0.0, f64::max)
    }

    /// The switch of [`moments`] is where the two branches' errors cross (the
    /// Hermite cubics, order 3): the branch taken is never worse than the other by
    /// more than a rounding, and within 5e-15 of `int |N_r|` everywhere.
    #[test]
    fn moment_switch_measured() {
        let mut worst: f64 = 0.0;
        let mut table = Vec::new();
        for i in 1..=64 {
            let theta = 0.0625 * i as f64;
            let (es, er) = (branch_error(3, theta, true), branch_error(3, theta, false));
            table.push(format!("{theta}:{es:.1e}/{er:.1e}"));
            let used = if theta < SERIES_BELOW { es } else { er };
            worst = worst.max(used);
            assert!(
                used <= 3.0 * es.min(er) + 1e-15,
                "theta {theta}: series {es:e} recursion {er:e}"
            );
        }
        eprintln!(
            "worst {worst:.1e}; theta:series/recursion {}",
            table.join(" ")
        );
        assert!(worst < 5e-15, "{worst:e}");
    }

    /// The bubbles' transforms through the spherical Bessel functions equal the
    /// compensated Gauss sums to 1e-14 of `int |psi_j|` at every order, for
    /// `theta` from 0 to 2000 of either sign (both branches of `j_n`).
    #[test]
    fn bubble_transforms_match_gauss_sums() {
        for p in 4..=MAX_ORDER {
            let mut worst: f64 = 0.0;
            let thetas = (0..=80)
                .map(|i| 0.1 * i as f64)
                .chain([12.5, 17.0, 33.3, 100.0, 2000.0]);
            for theta in thetas.flat_map(|t| [t, -t]) {
                let e = branch_error(p, theta, theta.abs() < SERIES_BELOW);
                worst = worst.max(e);
                assert!(e < 1e-14, "order {p} theta {theta}: {e:e}");
            }
            eprintln!("order {p}: worst {worst:.1e}");
        }
    }
}
