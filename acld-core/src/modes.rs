//! Assumed flexural mode shapes `X_m(xi)`, `xi = x/a` (Appendix A, `docs/model.md` section 3).
//!
//! Clamped and cantilever shapes are evaluated in the overflow-free form
//! `X = (1-s)/2 e^{b xi} + (1+s)/2 e^{-b xi} - cos(b xi) + s sin(b xi)`, with
//! `(1-s)` in closed form, so they are accurate to any mode number.
//!
//! Adding a boundary condition (say clamped-pinned): a variant of [`Boundary`] with its
//! name in `Boundary::name` and `FromStr` (the scenario's `boundary` key), and in
//! `Boundary::ALL` so that every test runs it; its characteristic root in `char_root`
//! (a well-conditioned form, as `cos b -/+ sech b = 0` here) and its first root in
//! `ModeShapes::new`; its `sigma` and the cancellation-free `1 - sigma` in the match of
//! `ModeShapes::new`; `norm_sq`. `eval_all` and `fourier_with` (the sound power's
//! far-field transform) need no change for shapes of the clamped family (growing and
//! decaying exponentials plus sin/cos); a new family needs its own branch there. The
//! finite elements take the boundary's fixed degrees of freedom in `fe.rs`
//! (`(w, w')` at each end). The orthonormality tests at the end of this file must pass
//! for it to m = 128.

use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

use crate::c64;

/// Boundary conditions of the beam (Appendix A).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Boundary {
    /// Simply supported at both ends: `X_m = sin(m pi xi)`.
    SimplySupported,
    /// Clamped at both ends: `cos(b) cosh(b) = 1`.
    Clamped,
    /// Clamped at `xi = 0`, free at `xi = 1`: `cos(b) cosh(b) = -1`.
    Cantilever,
}

impl Boundary {
    /// All boundary conditions.
    pub const ALL: [Boundary; 3] = [
        Boundary::SimplySupported,
        Boundary::Clamped,
        Boundary::Cantilever,
    ];

    /// The kebab-case name (as in scenario files).
    pub fn name(&self) -> &'static str {
        match self {
            Boundary::SimplySupported => "simply-supported",
            Boundary::Clamped => "clamped",
            Boundary::Cantilever => "cantilever",
        }
    }
}

impl fmt::Display for Boundary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Boundary {
    type Err = crate::AcldError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Boundary::ALL
            .into_iter()
            .find(|b| b.name() == s)
            .ok_or_else(|| {
                crate::error::invalid(
                    "boundary",
                    s,
                    "one of simply-supported, clamped, cantilever",
                )
            })
    }
}

/// Per-mode constants.
#[derive(Clone, Copy, Debug)]
struct Mode {
    beta: f64,
    sigma: f64,
    cos_b: f64,
    sin_b: f64,
    /// sign of `(1 - sigma)/2`.
    a_sign: f64,
    /// `ln |(1 - sigma)/2|`.
    a_ln: f64,
    /// `(1 - sigma)/2`, may underflow to 0 for huge beta.
    a: f64,
    /// `(1 - sigma)/2 * e^{beta}`, of order 1.
    a_eb: f64,
    /// `(1 + sigma)/2`.
    b: f64,
    /// `(1 + sigma)/2 * e^{-beta}`.
    b_emb: f64,
}

/// The first `count` mode shapes for one boundary condition (Appendix A).
#[derive(Clone, Debug)]
pub struct ModeShapes {
    boundary: Boundary,
    modes: Vec<Mode>,
}

/// Root of `f` bracketed by `[lo, hi]`, safeguarded Newton to full precision.
fn root(f: impl Fn(f64) -> (f64, f64), mut lo: f64, mut hi: f64, guess: f64) -> f64 {
    let flo = f(lo).0;
    let mut x = guess.clamp(lo, hi);
    for _ in 0..200 {
        let (fx, dfx) = f(x);
        if fx == 0.0 {
            return x;
        }
        if (fx < 0.0) == (flo < 0.0) {
            lo = x;
        } else {
            hi = x;
        }
        let mut next = x - fx / dfx;
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        let dx = next - x;
        x = next;
        if dx.abs() <= 2.0 * f64::EPSILON * x.abs() {
            break;
        }
    }
    x
}

/// `beta` of mode `m` (0-based) for clamped or cantilever, from the
/// well-conditioned forms `cos b -/+ sech b = 0`.
fn char_root(boundary: Boundary, m: usize) -> f64 {
    let sech = |b: f64| {
        let e = (-b).exp();
        2.0 * e / (1.0 + e * e)
    };
    let mf = m as f64;
    match boundary {
        Boundary::Cantilever => {
            // cos b cosh b = -1  <=>  cos b + sech b = 0; root m in (m pi, (m+1) pi).
            let f = |b: f64| {
                let s = sech(b);
                (b.cos() + s, -b.sin() - s * b.tanh())
            };
            let guess = if m == 0 {
                1.875
            } else {
                (2.0 * mf + 1.0) * PI / 2.0
            };
            root(f, mf * PI, (mf + 1.0) * PI, guess)
        }
        Boundary::Clamped => {
            // cos b cosh b = 1  <=>  cos b - sech b = 0; root m in ((m+1) pi, (m+2) pi).
            let f = |b: f64| {
                let s = sech(b);
                (b.cos() - s, -b.sin() + s * b.tanh())
            };
            root(
                f,
                (mf + 1.0) * PI,
                (mf + 2.0) * PI,
                (2.0 * mf + 3.0) * PI / 2.0,
            )
        }
        Boundary::SimplySupported => (mf + 1.0) * PI,
    }
}

impl Mode {
    fn new(boundary: Boundary, m: usize) -> Self {
        let beta = char_root(boundary, m);
        if boundary == Boundary::SimplySupported {
            let cos_b = if m & 1 == 0 { -1.0 } else { 1.0 };
            return Mode {
                beta,
                sigma: 0.0,
                cos_b,
                sin_b: 0.0,
                a_sign: 0.0,
                a_ln: f64::NEG_INFINITY,
                a: 0.0,
                a_eb: 0.0,
                b: 0.0,
                b_emb: 0.0,
            };
        }
        let (c, s) = (beta.cos(), beta.sin());
        let e = (-beta).exp();
        // Numerator and denominator of sigma multiplied by 2 e^{-b}; then
        // 1 - sigma = 2 e^{-b} num1 / den with num1 free of cancellation.
        let (sigma, num1, den) = match boundary {
            Boundary::Cantilever => {
                // sigma = (sinh b - sin b)/(cosh b + cos b)
                let den = 1.0 + e * e + 2.0 * c * e;
                let sigma = (1.0 - e * e - 2.0 * s * e) / den;
                (sigma, e + c + s, den)
            }
            _ => {
                // sigma = (cosh b - cos b)/(sinh b - sin b)
                let den = 1.0 - e * e - 2.0 * s * e;
                let sigma = (1.0 + e * e - 2.0 * c * e) / den;
                (sigma, -e + c - s, den)
            }
        };
        // (1 - sigma)/2 = e^{-b} num1 / den.
        let a_sign = num1.signum() * den.signum();
        let a_ln = -beta + num1.abs().ln() - den.abs().ln();
        let a_eb = num1 / den;
        Mode {
            beta,
            sigma,
            cos_b: c,
            sin_b: s,
            a_sign,
            a_ln,
            a: a_sign * a_ln.exp(),
            a_eb,
            b: 0.5 * (1.0 + sigma),
            b_emb: 0.5 * (1.0 + sigma) * e,
        }
    }
}

/// `int_0^1 e^{j q xi} dxi = (e^{jq} - 1)/(jq)`, given `e^{jq}`; series near 0.
#[inline]
fn e_int(q: f64, ejq: c64) -> c64 {
    if q.abs() < 0.5 {
        // sum_{n>=0} (jq)^n / (n+1)!
        let jq = c64::new(0.0, q);
        let mut term = c64::new(1.0, 0.0);
        let mut sum = term;
        for n in 1..20 {
            term = term * jq / (n as f64 + 1.0);
            sum += term;
        }
        sum
    } else {
        (ejq - 1.0) / c64::new(0.0, q)
    }
}

impl ModeShapes {
    /// The first `count` modes for `boundary`.
    pub fn new(boundary: Boundary, count: usize) -> Self {
        let modes = (0..count).map(|m| Mode::new(boundary, m)).collect();
        Self { boundary, modes }
    }

    /// Number of modes.
    pub fn count(&self) -> usize {
        self.modes.len()
    }

    /// The boundary condition.
    pub fn boundary(&self) -> Boundary {
        self.boundary
    }

    /// Eigenvalue `beta` of mode `m + 1` (Table 2's `R_m` column; `(m+1) pi` simply supported).
    pub fn beta(&self, m: usize) -> f64 {
        self.modes[m].beta
    }

    /// `sigma` of mode `m + 1` (Table 2's `k_m` column; 0 simply supported).
    pub fn sigma(&self, m: usize) -> f64 {
        self.modes[m].sigma
    }

    /// `int_0^1 X_m^2 dxi`: 1/2 simply supported, 1 clamped and cantilever.
    pub fn norm_sq(&self, m: usize) -> f64 {
        let _ = self.modes[m];
        match self.boundary {
            Boundary::SimplySupported => 0.5,
            _ => 1.0,
        }
    }

    /// `[X, X', X'', X''']` of mode `m + 1` at `xi` (derivatives in `xi`).
    pub fn eval_all(&self, m: usize, xi: f64) -> [f64; 4] {
        let md = &self.modes[m];
        let b = md.beta;
        let (sn, cs) = (b * xi).sin_cos();
        if self.boundary == Boundary::SimplySupported {
            return [sn, b * cs, -b * b * sn, -b * b * b * cs];
        }
        let g = md.a_sign * (b * xi + md.a_ln).exp();
        let h = md.b * (-b * xi).exp();
        let s = md.sigma;
        [
            g + h - cs + s * sn,
            b * (g - h + sn + s * cs),
            b * b * (g + h + cs - s * sn),
            b * b * b * (g - h - sn - s * cs),
        ]
    }

    /// `[X, dX/dxi, d2X/dxi2]` of mode `m + 1` at `xi` (Appendix A).
    pub fn eval(&self, m: usize, xi: f64) -> [f64; 3] {
        let [x, d1, d2, _] = self.eval_all(m, xi);
        [x, d1, d2]
    }

    /// `int_0^1 X_m(xi) e^{j kappa xi} dxi` in closed form (x-transform for Eq. 25).
    pub fn fourier_integral(&self, m: usize, kappa: f64) -> c64 {
        let (s, c) = kappa.sin_cos();
        self.fourier_with(m, kappa, c64::new(c, s))
    }

    /// `fourier_integral` for all modes at once, into `out` (length `count()`).
    pub fn fourier_row(&self, kappa: f64, out: &mut [c64]) {
        let (s, c) = kappa.sin_cos();
        let ejk = c64::new(c, s);
        for (m, o) in out.iter_mut().enumerate().take(self.modes.len()) {
            *o = self.fourier_with(m, kappa, ejk);
        }
    }

    #[inline]
    fn fourier_with(&self, m: usize, kappa: f64, ejk: c64) -> c64 {
        let md = &self.modes[m];
        let b = md.beta;
        let ejb = c64::new(md.cos_b, md.sin_b);
        let ep = e_int(kappa + b, ejk * ejb);
        let em = e_int(kappa - b, ejk * ejb.conj());
        // sin(b xi) -> (ep - em)/(2j); cos(b xi) -> (ep + em)/2.
        let sin_part = (ep - em) * c64::new(0.0, -0.5);
        if self.boundary == Boundary::SimplySupported {
            return sin_part;
        }
        let cos_part = (ep + em) * 0.5;
        let grow = (md.a_eb * ejk - md.a) / c64::new(b, kappa);
        let decay = (md.b - md.b_emb * ejk) / c64::new(b, -kappa);
        grow + decay - cos_part + md.sigma * sin_part
    }
}

/// The host's axial shapes over the whole beam, for the layerwise kinematics
/// (`docs/model.md` section 14): `S_i(xi) = sin(k_i xi)` with `k_i = i pi` when the host
/// is axially fixed at both ends, `k_i = (i - 1/2) pi` when it is fixed at `xi = 0` and
/// free at `xi = 1` (`i = 1..count`). Each set is orthogonal on `[0, 1]`, and so are
/// its derivatives, with `int_0^1 S_i^2 dxi = 1/2`.
#[derive(Clone, Debug, PartialEq)]
pub struct AxialShapes {
    wavenumbers: Vec<f64>,
}

impl AxialShapes {
    /// The first `count` shapes, fixed at `xi = 0`, and at `xi = 1` too if `fixed_fixed`.
    pub fn new(fixed_fixed: bool, count: usize) -> AxialShapes {
        let shift = if fixed_fixed { 0.0 } else { 0.5 };
        AxialShapes {
            wavenumbers: (1..=count)
                .map(|i| (i as f64 - shift) * std::f64::consts::PI)
                .collect(),
        }
    }
    /// Number of shapes.
    pub fn count(&self) -> usize {
        self.wavenumbers.len()
    }
    /// `k_i` (in xi).
    pub fn wavenumber(&self, i: usize) -> f64 {
        self.wavenumbers[i]
    }
    /// `[S_i, dS_i/dxi]` at `xi`.
    pub fn eval(&self, i: usize, xi: f64) -> [f64; 2] {
        let k = self.wavenumbers[i];
        let (s, c) = (k * xi).sin_cos();
        [s, k * c]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quadrature::composite;

    const TABLE2_CANTILEVER: [(f64, f64); 6] = [
        (0.7340955, 1.8751041),
        (1.0184664, 4.6940911),
        (0.9992245, 7.8547574),
        (1.0000336, 10.995541),
        (0.9999986, 14.137168),
        (1.0, 17.278745),
    ];
    const TABLE2_CLAMPED: [(f64, f64); 6] = [
        (0.9825022, 4.7300408),
        (1.0007773, 7.8532046),
        (0.9999665, 10.9956078),
        (1.0000015, 14.1371655),
        (0.9999999, 17.2787596),
        (1.0, 20.4203522),
    ];

    #[test]
    fn names_round_trip() {
        for b in Boundary::ALL {
            assert_eq!(b.name().parse::<Boundary>().unwrap(), b);
            assert_eq!(b.to_string(), b.name());
        }
        let err = "free".parse::<Boundary>().unwrap_err().to_string();
        assert!(err.contains("simply-supported") && err.contains("cantilever"));
        assert!(err.contains("clamped") && err.contains("free"));
    }

    #[test]
    fn beta_and_sigma_against_table_2() {
        let cases = [
            (Boundary::Cantilever, TABLE2_CANTILEVER),
            (Boundary::Clamped, TABLE2_CLAMPED),
        ];
        for (bc, table) in cases {
            let ms = ModeShapes::new(bc, 6);
            for (m, (sigma, beta)) in table.iter().enumerate() {
                let rel = (ms.beta(m) - beta).abs() / beta;
                // Table 2's cantilever m = 6 entry (17.278745) is a misprint of 17.2787596.
                let tol = if bc == Boundary::Cantilever && m == 5 {
                    1e-6
                } else {
                    1e-7
                };
                assert!(rel < tol, "{bc} m={m}: beta {} vs {beta}", ms.beta(m));
                // ... and its cantilever sigma_2 (1.0184664) of 1.0184673.
                let tol = if bc == Boundary::Cantilever && m == 1 {
                    1e-6
                } else {
                    1e-7
                };
                assert!((ms.sigma(m) - sigma).abs() < tol, "{bc} m={m}: sigma");
            }
        }
        // Asymptotics of Table 2 (m > 6) and the characteristic equations.
        let cl = ModeShapes::new(Boundary::Clamped, 48);
        let ca = ModeShapes::new(Boundary::Cantilever, 48);
        for m in 0..48 {
            let (bc, bf) = (cl.beta(m), ca.beta(m));
            let (mf, q) = (m as f64 + 1.0, PI / 2.0);
            assert!(m < 6 || (bc - (2.0 * mf + 1.0) * q).abs() < 1e-6);
            assert!(m < 6 || (bf - (2.0 * mf - 1.0) * q).abs() < 1e-6);
            // cos b cosh b = +-1 in the scaled form cos b = +-sech b.
            assert!((bc.cos() - 1.0 / bc.cosh()).abs() < 1e-15 * bc);
            assert!((bf.cos() + 1.0 / bf.cosh()).abs() < 1e-15 * bf);
        }
        let ss = ModeShapes::new(Boundary::SimplySupported, 3);
        assert_eq!(ss.beta(2), 3.0 * PI);
        assert_eq!(ss.sigma(1), 0.0);
    }

    #[test]
    fn beta_and_sigma_against_30_digit_reference() {
        // mpmath (30 digits): findroot of cos(b) cosh(b) -+ 1 and the sigma formulas.
        let cantilever = [
            (1.875104068711961, 0.7340955137589128),
            (4.694091132974175, 1.0184673187592194),
            (7.854757438237613, 0.9992244965174283),
            (10.995540734875467, 1.0000335532517134),
            (14.13716839104647, 0.9999985501086501),
            (17.278759532088236, 1.0000000626556284),
        ];
        let clamped = [
            (4.730040744862704, 0.9825022145762381),
            (7.853204624095838, 1.000777311907269),
            (10.995607838001671, 0.9999664501254088),
            (14.137165491257464, 1.0000014498976565),
            (17.27875965739948, 0.9999999373443833),
            (20.42035224562606, 1.000000002707595),
        ];
        for (bc, table) in [
            (Boundary::Cantilever, cantilever),
            (Boundary::Clamped, clamped),
        ] {
            let ms = ModeShapes::new(bc, 6);
            for (m, (beta, sigma)) in table.iter().enumerate() {
                assert!((ms.beta(m) - beta).abs() < 4e-15 * beta, "{bc} m={m}");
                assert!((ms.sigma(m) - sigma).abs() < 4e-15, "{bc} m={m}");
            }
        }
    }

    #[test]
    fn beta_to_full_precision_by_independent_bisection() {
        // Bisection on the product form in extended form: f(b) = cos(b) cosh(b) -+ 1,
        // reliable for small b, independent of the Newton code.
        for (bc, sign) in [(Boundary::Clamped, -1.0), (Boundary::Cantilever, 1.0)] {
            let ms = ModeShapes::new(bc, 5);
            for m in 0..5 {
                let f = |b: f64| b.cos() * b.cosh() + sign;
                let (mut lo, mut hi) = (ms.beta(m) - 1e-3, ms.beta(m) + 1e-3);
                assert!(f(lo) * f(hi) < 0.0);
                for _ in 0..100 {
                    let mid = 0.5 * (lo + hi);
                    if f(mid) * f(lo) > 0.0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                assert!((ms.beta(m) - lo).abs() < 1e-13, "{bc} m={m}");
            }
        }
    }

    /// Composite rule fine enough for beta ~ 130 and the 1/beta boundary layers.
    fn rule() -> (Vec<f64>, Vec<f64>) {
        composite(0.0, 1.0, 80, 24)
    }

    /// The largest departures from `int phi_i phi_j = norm_i delta_ij` (mass) and
    /// `int phi_i'' phi_j'' = norm_i beta_i^4 delta_ij` (stiffness), relative, over
    /// the rows `rows` of the first `n` modes of `bc` and every column `j <= i`, by
    /// the rule `(x, w)`.
    fn worst_orthogonality(
        bc: Boundary,
        n: usize,
        rows: impl Iterator<Item = usize>,
        x: &[f64],
        w: &[f64],
    ) -> (f64, f64) {
        let ms = ModeShapes::new(bc, n);
        let vals: Vec<Vec<[f64; 3]>> = (0..n)
            .map(|m| x.iter().map(|&t| ms.eval(m, t)).collect())
            .collect();
        let (mut worst_m, mut worst_k): (f64, f64) = (0.0, 0.0);
        for i in rows {
            for j in 0..=i {
                let (mut mass, mut stiff) = (0.0, 0.0);
                for (q, wq) in w.iter().enumerate() {
                    mass += wq * vals[i][q][0] * vals[j][q][0];
                    stiff += wq * vals[i][q][2] * vals[j][q][2];
                }
                let nrm = ms.norm_sq(i);
                let (bi, bj) = (ms.beta(i), ms.beta(j));
                let em = mass / nrm - if i == j { 1.0 } else { 0.0 };
                let ek = stiff / (nrm * bi * bi * bj * bj) - if i == j { 1.0 } else { 0.0 };
                worst_m = worst_m.max(em.abs());
                worst_k = worst_k.max(ek.abs());
            }
        }
        (worst_m, worst_k)
    }

    #[test]
    fn orthogonality_mass_and_stiffness_to_mode_40() {
        let (x, w) = rule();
        let n = 40;
        for bc in Boundary::ALL {
            let (worst_m, worst_k) = worst_orthogonality(bc, n, 0..n, &x, &w);
            eprintln!("{bc}: worst mass {worst_m:e}, stiffness {worst_k:e}");
            assert!(worst_m < 1e-10, "{bc}: mass orthogonality {worst_m:e}");
            assert!(worst_k < 1e-10, "{bc}: stiffness orthogonality {worst_k:e}");
        }
    }

    /// The stable evaluation holds to mode 128 (beta ~ 400): the cap
    /// [`crate::layout::MAX_MODES`] rests on this test.
    #[test]
    fn orthogonality_mass_and_stiffness_to_mode_128() {
        let (x, w) = composite(0.0, 1.0, 320, 24);
        let n = 128;
        for bc in Boundary::ALL {
            let rows = (0..n).step_by(3).chain([n - 1]);
            let (worst_m, worst_k) = worst_orthogonality(bc, n, rows, &x, &w);
            eprintln!("{bc}: worst mass {worst_m:e}, stiffness {worst_k:e} to mode {n}");
            assert!(worst_m < 1e-10, "{bc}: mass orthogonality {worst_m:e}");
            assert!(worst_k < 1e-10, "{bc}: stiffness orthogonality {worst_k:e}");
        }
    }

    #[test]
    fn boundary_conditions_hold() {
        let n = 60;
        for bc in Boundary::ALL {
            let ms = ModeShapes::new(bc, n);
            for m in 0..n {
                let b = ms.beta(m);
                let at0 = ms.eval_all(m, 0.0);
                let at1 = ms.eval_all(m, 1.0);
                let tol = 1e-12;
                match bc {
                    Boundary::SimplySupported => {
                        assert!(at0[0].abs() < tol && at1[0].abs() < tol);
                        assert!(at0[2].abs() / (b * b) < tol && at1[2].abs() / (b * b) < tol);
                    }
                    Boundary::Clamped => {
                        assert!(at0[0].abs() < tol && at0[1].abs() / b < tol, "{m}");
                        assert!(at1[0].abs() < tol, "{bc} {m}: X(1) = {}", at1[0]);
                        assert!(at1[1].abs() / b < tol, "{bc} {m}: X'(1) = {}", at1[1]);
                    }
                    Boundary::Cantilever => {
                        assert!(at0[0].abs() < tol && at0[1].abs() / b < tol, "{m}");
                        assert!(at1[2].abs() / (b * b) < tol, "{m}: X'' = {}", at1[2]);
                        assert!(at1[3].abs() / (b * b * b) < tol, "{m}: X''' = {}", at1[3]);
                        // Free-end amplitude |X(1)| = 2 for these normalized shapes.
                        assert!((at1[0].abs() - 2.0).abs() < 1e-10);
                    }
                }
            }
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        for bc in Boundary::ALL {
            let ms = ModeShapes::new(bc, 45);
            for m in [0, 3, 17, 44] {
                for xi in [0.013, 0.31, 0.77, 0.995] {
                    let h = 1e-5;
                    let v = ms.eval_all(m, xi);
                    let (p, q) = (ms.eval_all(m, xi + h), ms.eval_all(m, xi - h));
                    let b = ms.beta(m);
                    for d in 0..3 {
                        let fd = (p[d] - q[d]) / (2.0 * h);
                        let scale = b.powi(d as i32 + 1);
                        assert!(
                            (fd - v[d + 1]).abs() / scale < 1e-6,
                            "{bc} m={m} xi={xi} d={d}: {fd} vs {}",
                            v[d + 1]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn fourier_integral_against_quadrature() {
        let (x, w) = composite(0.0, 1.0, 120, 24);
        let mut worst: f64 = 0.0;
        for bc in Boundary::ALL {
            let ms = ModeShapes::new(bc, 48);
            let mut row = vec![c64::new(0.0, 0.0); 48];
            for m in [0, 1, 2, 5, 11, 23, 39, 47] {
                let b = ms.beta(m);
                let kappas = [
                    0.0,
                    1e-9,
                    -1e-3,
                    0.7,
                    -3.3,
                    b,
                    -b,
                    b + 1e-9,
                    b - 2e-4,
                    -b + 0.4,
                    b + 0.6,
                    17.0,
                    -55.5,
                    99.0,
                    -100.0,
                ];
                for &k in &kappas {
                    let f = ms.fourier_integral(m, k);
                    let mut q = c64::new(0.0, 0.0);
                    for (t, wt) in x.iter().zip(&w) {
                        q += *wt * ms.eval(m, *t)[0] * c64::new(0.0, k * t).exp();
                    }
                    // Relative to |F| or to the typical size 1/(1 + beta), whichever is larger
                    // (some F vanish by symmetry, e.g. even simply supported modes at kappa = 0).
                    let scale = q.norm().max(1.0 / (1.0 + b));
                    let err = (f - q).norm() / scale;
                    worst = worst.max(err);
                    assert!(err < 1e-10, "{bc} m={m} kappa={k}: {f} vs {q}");
                    ms.fourier_row(k, &mut row);
                    assert_eq!(row[m], f);
                }
            }
        }
        eprintln!("fourier_integral worst relative error {worst:e}");
    }

    #[test]
    fn fourier_integral_at_zero_is_mean() {
        // Independent closed forms: int sin(m pi xi) = (1 - cos m pi)/(m pi); for the
        // beam functions X'''' = beta^4 X, so int X = (X'''(1) - X'''(0))/beta^4.
        let ms = ModeShapes::new(Boundary::SimplySupported, 10);
        for m in 0..10 {
            let n = (m + 1) as f64;
            let exact = (1.0 - (n * PI).cos()) / (n * PI);
            assert!((ms.fourier_integral(m, 0.0).re - exact).abs() < 1e-15);
            assert!(ms.fourier_integral(m, 0.0).im.abs() < 1e-15);
        }
        for bc in [Boundary::Clamped, Boundary::Cantilever] {
            let ms = ModeShapes::new(bc, 48);
            for m in 0..48 {
                let b = ms.beta(m);
                let exact = (ms.eval_all(m, 1.0)[3] - ms.eval_all(m, 0.0)[3]) / b.powi(4);
                let f = ms.fourier_integral(m, 0.0);
                assert!((f.re - exact).abs() < 1e-13, "{bc} m={m}: {f} vs {exact}");
                assert!(f.im.abs() < 1e-15);
            }
        }
    }
}
