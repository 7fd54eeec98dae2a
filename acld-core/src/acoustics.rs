//! Radiated sound power of the baffled beam (Eq. 25, `docs/model.md` section 11) and
//! the dB scales of that section.
//!
//! Far field: `P = j omega rho0 e^{-jkr}/(2 pi r) int int v e^{j k sin th (x cos ph + y sin ph)} dy dx`,
//! `Pi = int_0^{2pi} int_0^{pi/2} |P|^2 r^2 sin th / (2 rho0 c) dth dph` (Eq. 25a). With
//! `w = sum_m W_m X_m(x/a)` this is
//! `Pi = omega^4 rho0 a^2 b^2 / (8 pi^2 c) int int sinc^2(k_y b/2) |sum_m W_m F_m(k_x a)|^2 sin th dth dph`,
//! `F_m` = [`ModeShapes::fourier_integral`]. The integrand is even under
//! `ph -> 2 pi - ph`, and `ph -> pi - ph` conjugates `F_m`, so only the quarter
//! `th, ph in [0, pi/2]` is integrated. The quarter is parametrized about the beam's
//! axis (see [`Radiator`]): `k_x = k sin al`, `k_y = k cos al sin be`,
//! `sin th dth dph = cos al dal dbe`, so the transforms are needed on the `al` nodes
//! only and `sinc^2` integrates over `be` into one weight per node. Per frequency,
//! [`Radiator::prepare`] costs `n_al N5` transforms and `n_al n_be` polynomial
//! `sinc`s; each [`Radiator::sound_power`] then costs `4 n_al N5` multiply-adds.

use std::f64::consts::PI;

use crate::c64;
use crate::modes::ModeShapes;
use crate::quadrature::GaussLegendre;

/// The acoustic medium.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Air {
    /// Density `rho0` (kg/m^3), default 1.21.
    pub density: f64,
    /// Speed of sound `c` (m/s), default 343.
    pub sound_speed: f64,
}

impl Default for Air {
    fn default() -> Self {
        Self {
            density: 1.21,
            sound_speed: 343.0,
        }
    }
}

/// Floor returned by [`power_db`] and [`energy_db`] for non-positive input.
pub const DB_FLOOR: f64 = -400.0;

fn db_re_1e12(x: f64) -> f64 {
    if x > 0.0 {
        (10.0 * (x / 1e-12).log10()).max(DB_FLOOR)
    } else {
        DB_FLOOR
    }
}

/// Sound power level `10 log10(W / 1e-12)` dB; [`DB_FLOOR`] for `W <= 0` or NaN.
pub fn power_db(watts: f64) -> f64 {
    db_re_1e12(watts)
}

/// Energy level `10 log10(J / 1e-12)` dB (section 6); [`DB_FLOOR`] for `J <= 0` or NaN.
pub fn energy_db(joules: f64) -> f64 {
    db_re_1e12(joules)
}

/// `sin(t)/t`, with the limit 1 at 0.
#[inline]
fn sinc(t: f64) -> f64 {
    if t.abs() < 1e-4 {
        1.0 - t * t / 6.0
    } else {
        t.sin() / t
    }
}

/// `sin(t)/t` without a libm call for `|t| <= 1`: its Taylor series to `t^16`
/// (truncation below `t^18 / 19! < 1e-17`), else `sin(t)/t`.
#[inline]
fn sinc_fast(t: f64) -> f64 {
    let t2 = t * t;
    if t2 <= 1.0 {
        // sum_{n=0..8} (-t^2)^n / (2n+1)!, Horner.
        const C: [f64; 9] = [
            1.0,
            -1.0 / 6.0,
            1.0 / 120.0,
            -1.0 / 5040.0,
            1.0 / 362_880.0,
            -1.0 / 39_916_800.0,
            1.0 / 6_227_020_800.0,
            -1.0 / 1_307_674_368_000.0,
            1.0 / 355_687_428_096_000.0,
        ];
        let mut p = C[8];
        for c in C[..8].iter().rev() {
            p = p * t2 + c;
        }
        p
    } else {
        t.sin() / t
    }
}

/// The largest angle order [`default_angle_orders`] gives.
pub const MAX_ANGLE_ORDER: usize = 400;

/// Gauss-Legendre orders `(n_alpha, n_beta)` used by [`Radiator::new`]:
/// `16 + ceil(k L / 2)` with `k` at 2 kHz and `L = max(length, width)`
/// (22 for a 0.3 m beam; 16 points already give 1e-14 there).
pub fn default_angle_orders(length: f64, width: f64, air: Air) -> (usize, usize) {
    let k_max = 2.0 * PI * 2000.0 / air.sound_speed;
    let kl = k_max * length.abs().max(width.abs());
    // Capped: validated layouts stay far below; a direct API call cannot ask for millions.
    let n = (16 + (0.5 * kl).ceil() as usize).min(MAX_ANGLE_ORDER);
    (n, n)
}

/// Far-field sound power of one baffled beam (Eq. 25), built once per beam.
///
/// The quarter hemisphere is parametrized about the beam's axis `x`: direction
/// `(sin al, cos al sin be, cos al cos be)`, `al, be in [0, pi/2]`, solid angle
/// `cos al d al d be`. The wavenumber along the beam, `k sin al`, then depends on
/// `al` only, so the modal transforms `F_m` are evaluated on the `al` nodes alone
/// (`n_alpha x N5` per frequency instead of one per mode per angle pair), and the
/// width's `sinc^2(k_y b / 2)` folds into one weight per `al` node.
#[derive(Clone, Debug)]
pub struct Radiator {
    length: f64,
    width: f64,
    air: Air,
    modes: ModeShapes,
    n_theta: usize,
    n_phi: usize,
    /// `sin al` per `al` node.
    sin_al: Vec<f64>,
    /// `cos al` per `al` node.
    cos_al: Vec<f64>,
    /// `2 w_al cos al` per `al` node (2: the mirror half `k_y < 0`).
    base: Vec<f64>,
    /// `sin be` per `be` node.
    sin_be: Vec<f64>,
    /// `w_be` per `be` node.
    w_be: Vec<f64>,
}

/// Per-frequency tables of a [`Radiator`]; reuse across calls, no allocation in the hot path.
#[derive(Clone, Debug)]
pub struct RadiationWorkspace {
    omega: f64,
    /// Basis functions per row of `factors`.
    count: usize,
    /// `F_m(k a sin al)`, node-major.
    factors: Vec<c64>,
    /// Full weight per `al` node: quadrature, `cos al`, the `be` integral of
    /// `sinc^2` of the width, prefactor.
    weights: Vec<f64>,
}

impl RadiationWorkspace {
    /// The angular frequency of the last [`Radiator::prepare`] (NaN before).
    pub fn omega(&self) -> f64 {
        self.omega
    }
}

impl Radiator {
    /// A radiator of `length` x `width` (m) in a rigid baffle with the orders of
    /// [`default_angle_orders`].
    pub fn new(length: f64, width: f64, modes: &ModeShapes, air: Air) -> Self {
        let (nt, np) = default_angle_orders(length, width, air);
        Self::with_orders(length, width, modes, air, nt, np)
    }

    /// As [`Radiator::new`] with explicit Gauss-Legendre orders in the two angles
    /// `al` (about the beam's axis) and `be` (across it), each over `[0, pi/2]`.
    pub fn with_orders(
        length: f64,
        width: f64,
        modes: &ModeShapes,
        air: Air,
        n_theta: usize,
        n_phi: usize,
    ) -> Self {
        let (al, wal) = GaussLegendre::new(n_theta).mapped(0.0, PI / 2.0);
        let (be, wbe) = GaussLegendre::new(n_phi).mapped(0.0, PI / 2.0);
        Self {
            length,
            width,
            air,
            modes: modes.clone(),
            n_theta,
            n_phi,
            sin_al: al.iter().map(|a| a.sin()).collect(),
            cos_al: al.iter().map(|a| a.cos()).collect(),
            base: al
                .iter()
                .zip(&wal)
                .map(|(a, w)| 2.0 * w * a.cos())
                .collect(),
            sin_be: be.iter().map(|b| b.sin()).collect(),
            w_be: wbe,
        }
    }

    /// The Gauss-Legendre orders `(n_alpha, n_beta)`.
    pub fn orders(&self) -> (usize, usize) {
        (self.n_theta, self.n_phi)
    }

    /// The mode shapes (a copy of those given to the constructor).
    pub fn modes(&self) -> &ModeShapes {
        &self.modes
    }

    /// A workspace sized for this radiator.
    pub fn workspace(&self) -> RadiationWorkspace {
        self.workspace_for(self.modes.count())
    }

    /// A workspace for a basis of `count` functions of `w` other than the modes
    /// (see [`Radiator::prepare_with`]).
    pub fn workspace_for(&self, count: usize) -> RadiationWorkspace {
        let nodes = self.base.len();
        RadiationWorkspace {
            omega: f64::NAN,
            count,
            factors: vec![c64::new(0.0, 0.0); nodes * count],
            weights: vec![0.0; nodes],
        }
    }

    /// `omega^4 rho0 a^2 b^2 / (8 pi^2 c)`.
    fn prefactor(&self, omega: f64) -> f64 {
        let (a, b) = (self.length, self.width);
        omega.powi(4) * self.air.density * a * a * b * b / (8.0 * PI * PI * self.air.sound_speed)
    }

    /// `int_0^{pi/2} sinc^2(c sin be) d be` by the `be` rule.
    #[inline]
    fn width_integral(&self, c: f64) -> f64 {
        let mut g = 0.0;
        for (sb, wb) in self.sin_be.iter().zip(&self.w_be) {
            let s = sinc_fast(c * sb);
            g += wb * s * s;
        }
        g
    }

    /// Fills `ws` with the modal far-field factors at `omega` (rad/s).
    pub fn prepare(&self, omega: f64, ws: &mut RadiationWorkspace) {
        self.prepare_with(omega, ws, |kappa, row| self.modes.fourier_row(kappa, row))
    }

    /// [`Radiator::prepare`] for any basis of `w`: `fill(kappa, row)` writes the
    /// transforms `int_0^1 N_d(a xi) e^{j kappa xi} dxi` of the workspace's
    /// `count` basis functions (e.g. the finite elements' shape functions).
    pub fn prepare_with(
        &self,
        omega: f64,
        ws: &mut RadiationWorkspace,
        mut fill: impl FnMut(f64, &mut [c64]),
    ) {
        let n = ws.count;
        let k = omega / self.air.sound_speed;
        let pre = self.prefactor(omega);
        if n > 0 {
            for (row, sa) in ws.factors.chunks_exact_mut(n).zip(&self.sin_al) {
                fill(k * self.length * sa, row);
            }
        }
        let half_kb = 0.5 * k * self.width;
        for ((wgt, ca), base) in ws.weights.iter_mut().zip(&self.cos_al).zip(&self.base) {
            *wgt = pre * base * self.width_integral(half_kb * ca);
        }
        ws.omega = omega;
    }

    /// Time-averaged sound power (W) of flexural amplitudes `w` (m, one per mode)
    /// at the frequency of the last [`Radiator::prepare`] (Eq. 25).
    pub fn sound_power(&self, ws: &RadiationWorkspace, w: &[c64]) -> f64 {
        let n = ws.count;
        assert_eq!(w.len(), n, "one amplitude per basis function");
        if n == 0 {
            return 0.0;
        }
        // With P = sum Re W Re F, Q = sum Im W Im F, R = sum Re W Im F, S = sum Im W Re F:
        // |sum W F|^2 + |sum W conj F|^2 = 2 (P^2 + Q^2 + R^2 + S^2).
        let mut acc = 0.0;
        for (row, wgt) in ws.factors.chunks_exact(n).zip(&ws.weights) {
            let (mut p, mut q, mut r, mut s) = (0.0, 0.0, 0.0, 0.0);
            for (f, wm) in row.iter().zip(w) {
                p += wm.re * f.re;
                q += wm.im * f.im;
                r += wm.re * f.im;
                s += wm.im * f.re;
            }
            acc += wgt * 2.0 * (p * p + q * q + r * r + s * s);
        }
        acc
    }

    /// [`Radiator::prepare`] then [`Radiator::sound_power`] (allocates a workspace).
    pub fn sound_power_at(&self, omega: f64, w: &[c64]) -> f64 {
        let mut ws = self.workspace();
        self.prepare(omega, &mut ws);
        self.sound_power(&ws, w)
    }

    /// Sound power (W) of any displacement profile `w(x)`, uniform across the
    /// width, given its x-transform `transform(kappa) = int_0^1 w(a xi) e^{j kappa xi} dxi` (m).
    pub fn sound_power_profile(&self, omega: f64, transform: impl Fn(f64) -> c64) -> f64 {
        let k = omega / self.air.sound_speed;
        let pre = self.prefactor(omega);
        let half_kb = 0.5 * k * self.width;
        let mut acc = 0.0;
        for ((sa, ca), base) in self.sin_al.iter().zip(&self.cos_al).zip(&self.base) {
            let kappa = k * self.length * sa;
            let t = transform(kappa).norm_sqr() + transform(-kappa).norm_sqr();
            acc += base * self.width_integral(half_kb * ca) * t;
        }
        pre * acc
    }
}

impl Radiator {
    /// [`Radiator::sound_power_profile`] with both transforms at once:
    /// `pair(kappa) = (transform(kappa), transform(-kappa))`.
    pub fn sound_power_pairs(&self, omega: f64, pair: impl Fn(f64) -> (c64, c64)) -> f64 {
        let k = omega / self.air.sound_speed;
        let pre = self.prefactor(omega);
        let half_kb = 0.5 * k * self.width;
        let mut acc = 0.0;
        for ((sa, ca), base) in self.sin_al.iter().zip(&self.cos_al).zip(&self.base) {
            let (p, m) = pair(k * self.length * sa);
            acc += base * self.width_integral(half_kb * ca) * (p.norm_sqr() + m.norm_sqr());
        }
        pre * acc
    }
}

/// Sound power (W) by elemental radiators (the check of `docs/model.md` section 11):
/// `elements_x` strips along x, enough elements across the width that each is
/// at most `0.1/k` wide, velocities at element centres, `Pi = v^H R v` with
/// `R_ij = omega^2 rho0 A_e^2/(4 pi c) sin(k r_ij)/(k r_ij)`.
pub fn elemental_sound_power(
    length: f64,
    width: f64,
    modes: &ModeShapes,
    w: &[c64],
    omega: f64,
    air: Air,
    elements_x: usize,
) -> f64 {
    assert_eq!(w.len(), modes.count(), "one amplitude per mode");
    elemental_profile_power(length, width, omega, air, elements_x, |xi| {
        w.iter()
            .enumerate()
            .map(|(m, wm)| wm * modes.eval(m, xi)[0])
            .sum()
    })
}

/// Elemental radiators for any displacement profile `w(xi)` uniform across the width.
fn elemental_profile_power(
    length: f64,
    width: f64,
    omega: f64,
    air: Air,
    elements_x: usize,
    w: impl Fn(f64) -> c64,
) -> f64 {
    let nx = elements_x.max(1);
    let k = omega / air.sound_speed;
    let ny = ((k * width / 0.1).ceil() as usize).max(1);
    let (dx, dy) = (length / nx as f64, width / ny as f64);
    let area = dx * dy;
    // Velocities v_i = j omega w(x_i), the same in every element across the width.
    let v: Vec<c64> = (0..nx)
        .map(|i| c64::new(0.0, omega) * w((i as f64 + 0.5) / nx as f64))
        .collect();
    // R depends on |ix - jx| and |iy - jy| only: S(d) = sum over element pairs
    // across the width at x-offset d of sinc(k r).
    let s: Vec<f64> = (0..nx)
        .map(|d| {
            let rx = d as f64 * dx;
            (0..ny)
                .map(|e| {
                    let ry = e as f64 * dy;
                    let mult = if e == 0 { ny } else { 2 * (ny - e) } as f64;
                    mult * sinc(k * (rx * rx + ry * ry).sqrt())
                })
                .sum()
        })
        .collect();
    let mut acc = 0.0;
    for i in 0..nx {
        acc += v[i].norm_sqr() * s[0];
        for j in i + 1..nx {
            acc += 2.0 * (v[i].conj() * v[j]).re * s[j - i];
        }
    }
    omega * omega * air.density * area * area / (4.0 * PI * air.sound_speed) * acc
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::modes::Boundary;

    /// Deterministic pseudo-random complex amplitudes.
    fn random_w(n: usize, seed: u64) -> Vec<c64> {
        let mut rng = acld_testkit::Rng::new(seed);
        (0..n).map(|_| rng.csquare(1.0) * 1e-6).collect()
    }

    fn omega(f: f64) -> f64 {
        2.0 * PI * f
    }

    #[test]
    fn db_scales() {
        assert_eq!(power_db(1e-12), 0.0);
        assert!((power_db(1.0) - 120.0).abs() < 1e-12);
        assert!((energy_db(1e-9) - 30.0).abs() < 1e-12);
        for x in [0.0, -1.0, -0.0, f64::NAN, f64::NEG_INFINITY, 1e-320] {
            assert!(power_db(x).is_finite(), "{x}");
            assert!(energy_db(x).is_finite(), "{x}");
            assert!(power_db(x) >= DB_FLOOR);
        }
        assert_eq!(power_db(0.0), DB_FLOOR);
        assert_eq!(energy_db(-3.0), DB_FLOOR);
        assert_eq!(power_db(f64::INFINITY), f64::INFINITY);
        assert_eq!(default_angle_orders(0.3, 0.0127, Air::default()), (22, 22));
    }

    #[test]
    fn air_defaults_and_serde() {
        let a = Air::default();
        assert_eq!((a.density, a.sound_speed), (1.21, 343.0));
        let b: Air = toml::from_str("density = 1.2").unwrap();
        assert_eq!((b.density, b.sound_speed), (1.2, 343.0));
        assert_eq!(toml::from_str::<Air>("").unwrap(), a);
        assert!(toml::from_str::<Air>("rho = 1.2").is_err());
    }

    #[test]
    fn far_field_matches_elemental_radiators() {
        let (a, b) = (0.261, 0.0127);
        let mut worst: f64 = 0.0;
        for bc in Boundary::ALL {
            let modes = ModeShapes::new(bc, 12);
            let rad = Radiator::new(a, b, &modes, Air::default());
            let mut ws = rad.workspace();
            for f in [10.0, 100.0, 300.0, 1000.0] {
                rad.prepare(omega(f), &mut ws);
                let mut cases = vec![random_w(12, 7 + f as u64), random_w(12, 99)];
                for m in 0..12 {
                    let mut e = vec![c64::new(0.0, 0.0); 12];
                    e[m] = c64::new(0.0, 1e-6);
                    cases.push(e);
                }
                for w in &cases {
                    let far = rad.sound_power(&ws, w);
                    let elem =
                        elemental_sound_power(a, b, &modes, w, omega(f), Air::default(), 400);
                    let rel = (far - elem).abs() / elem;
                    worst = worst.max(rel);
                    assert!(rel < 0.01, "{bc} {f} Hz: far {far:e} vs elemental {elem:e}");
                }
            }
        }
        eprintln!("far field vs elemental: worst relative difference {worst:e}");
    }

    #[test]
    fn angle_order_convergence() {
        let mut worst: f64 = 0.0;
        for (a, b) in [(0.261, 0.0127), (0.3, 0.0127), (0.3, 0.05), (0.3, 0.3)] {
            for bc in Boundary::ALL {
                let modes = ModeShapes::new(bc, 12);
                let air = Air::default();
                let rad = Radiator::new(a, b, &modes, air);
                let (nt, np) = rad.orders();
                let fine = Radiator::with_orders(a, b, &modes, air, 2 * nt, 2 * np);
                for f in [1000.0, 2000.0] {
                    for seed in [1, 2, 3] {
                        let w = random_w(12, seed);
                        let p1 = rad.sound_power_at(omega(f), &w);
                        let p2 = fine.sound_power_at(omega(f), &w);
                        let rel = (p1 - p2).abs() / p2;
                        worst = worst.max(rel);
                        assert!(rel < 1e-8, "{bc} a={a} {f} Hz: {p1:e} vs {p2:e}");
                    }
                    for m in 0..12 {
                        let mut w = vec![c64::new(0.0, 0.0); 12];
                        w[m] = c64::new(1e-6, 0.0);
                        let p1 = rad.sound_power_at(omega(f), &w);
                        let p2 = fine.sound_power_at(omega(f), &w);
                        let rel = (p1 - p2).abs() / p2;
                        worst = worst.max(rel);
                        assert!(rel < 1e-8, "{bc} a={a} mode {m} {f} Hz: {p1:e} vs {p2:e}");
                    }
                }
            }
        }
        eprintln!("angle convergence: worst relative change on doubling {worst:e}");
    }

    /// `int_0^1 e^{j kappa xi} dxi`.
    fn uniform_transform(kappa: f64) -> c64 {
        if kappa.abs() < 1e-6 {
            c64::new(1.0, 0.5 * kappa)
        } else {
            (c64::new(0.0, kappa).exp() - 1.0) / c64::new(0.0, kappa)
        }
    }

    #[test]
    fn piston_low_ka_limit() {
        let (a, b) = (0.261, 0.0127);
        let air = Air::default();
        let modes = ModeShapes::new(Boundary::SimplySupported, 1);
        let rad = Radiator::new(a, b, &modes, air);
        // ka = 1e-3 and 1e-2: Pi = rho0 c k^2 (ab)^2 |U|^2/(4 pi) (1 + O((ka)^2)), U = omega * 1 m.
        for ka in [1e-3, 1e-2] {
            let k = ka / a;
            let om = k * air.sound_speed;
            let pi = rad.sound_power_profile(om, uniform_transform);
            let exact =
                air.density * air.sound_speed * k * k * (a * b).powi(2) * om * om / (4.0 * PI);
            let rel = (pi - exact).abs() / exact;
            eprintln!("piston ka={ka}: relative deviation {rel:e}");
            assert!(rel < 2.0 * ka * ka, "ka={ka}: {pi:e} vs {exact:e}");
        }
        // Modal form: a uniform displacement as 200 simply supported modes,
        // W_m = 4/(m pi) for odd m; low-ka power of the truncated field.
        let n = 200;
        let modes = ModeShapes::new(Boundary::SimplySupported, n);
        let w: Vec<c64> = (0..n)
            .map(|m| {
                let mm = (m + 1) as f64;
                c64::new(if m & 1 == 0 { 4.0 / (mm * PI) } else { 0.0 }, 0.0)
            })
            .collect();
        let rad = Radiator::new(a, b, &modes, air);
        let k = 1e-3 / a;
        let om = k * air.sound_speed;
        let vol: c64 = (0..n).map(|m| w[m] * modes.fourier_integral(m, 0.0)).sum();
        let pi = rad.sound_power_at(om, &w);
        let piston = air.density * air.sound_speed * k * k * (a * b).powi(2) * om * om / (4.0 * PI);
        let truncated = piston * vol.norm_sqr();
        assert!((pi - truncated).abs() / truncated < 2e-6);
        assert!((pi - piston).abs() / piston < 5e-3, "{pi:e} vs {piston:e}");
    }

    #[test]
    fn piston_far_field_matches_elemental_at_high_ka() {
        // Uniform velocity, ka up to ~10 and a wide plate: exercises both angles.
        let air = Air::default();
        let modes = ModeShapes::new(Boundary::SimplySupported, 1);
        for (a, b, f) in [
            (0.3, 0.0127, 2000.0),
            (0.261, 0.1, 1000.0),
            (0.3, 0.3, 1500.0),
        ] {
            let rad = Radiator::new(a, b, &modes, air);
            let far = rad.sound_power_profile(omega(f), uniform_transform);
            let elem = elemental_profile_power(a, b, omega(f), air, 600, |_| c64::new(1.0, 0.0));
            let rel = (far - elem).abs() / elem;
            eprintln!("piston a={a} b={b} {f} Hz: far vs elemental {rel:e}");
            assert!(rel < 2e-3, "{far:e} vs {elem:e}");
        }
    }

    #[test]
    fn workspace_reuse_and_symmetries() {
        let modes = ModeShapes::new(Boundary::Cantilever, 12);
        let rad = Radiator::new(0.261, 0.0127, &modes, Air::default());
        let mut ws = rad.workspace();
        let w = random_w(12, 5);
        rad.prepare(omega(500.0), &mut ws);
        let p = rad.sound_power(&ws, &w);
        rad.prepare(omega(900.0), &mut ws);
        rad.prepare(omega(500.0), &mut ws);
        assert_eq!(rad.sound_power(&ws, &w), p);
        assert_eq!(ws.omega(), omega(500.0));
        // Pi is quadratic and phase-invariant, and the conjugate field radiates the same.
        let w2: Vec<c64> = w.iter().map(|z| z * c64::new(0.0, 2.0)).collect();
        assert!((rad.sound_power(&ws, &w2) - 4.0 * p).abs() < 1e-12 * p);
        let wc: Vec<c64> = w.iter().map(|z| z.conj()).collect();
        assert!((rad.sound_power(&ws, &wc) - p).abs() < 1e-12 * p);
        assert!(p > 0.0);
    }
}
