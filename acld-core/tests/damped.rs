//! Damped modes (`Model::damped_modes`) against independent computations: the
//! characteristic determinant, the forced response, the undamped modes, the
//! closed-form sixth-order sandwich solution of a fully covered simply supported
//! beam, and the Ross-Kerwin-Ungar (RKU) formula.
//!
//! Run with `--nocapture` to see the agreement numbers.

use acld_core::layout::{Method, PointForce};
use acld_core::viscoelastic::{ConstantModulus, ModulusModel, PaperEq24};
use acld_core::{c64, scenarios, Boundary, DampedMode, Layout, Model, Patch, Scenario};
use acld_testkit::fe::{fixed_point, rel, Sandwich};
use faer::Mat;
use std::f64::consts::PI;

/// On the assumed modes: these checks are about the modal matrices (the default
/// is the elements since issue 15).
fn model_of(mut s: Scenario) -> Model {
    s.discretization.method = Method::Modes;
    Model::new(&Layout::new(s).unwrap()).unwrap()
}

fn with_modulus(mut s: Scenario, g: ModulusModel, eta_b: f64) -> Scenario {
    for p in &mut s.patches {
        p.viscoelastic.modulus = g.clone();
    }
    s.beam.loss_factor = eta_b;
    s
}

fn constant(storage: f64, loss_factor: f64) -> ModulusModel {
    ModulusModel::Constant(ConstantModulus {
        storage,
        loss_factor,
    })
}

/// `K_e + sum_k G_k K_G^k + j eta_b K_b - lambda M`, assembled from the public matrices.
fn dynamic_matrix(m: &Model, g: &[c64], lambda: c64) -> Mat<c64> {
    let n = m.n_dof();
    let eta_b = m.host_loss_factor();
    Mat::from_fn(n, n, |i, j| {
        let mut v = c64::new(m.stiffness()[(i, j)], eta_b * m.bending()[(i, j)])
            - lambda * m.mass()[(i, j)];
        for (kg, gk) in m.shear().iter().zip(g) {
            v += gk * kg[(i, j)];
        }
        v
    })
}

/// `sigma_min / sigma_max` of a complex matrix.
fn sv_ratio(a: &Mat<c64>) -> f64 {
    let s = a.singular_values().unwrap();
    let hi = s.iter().cloned().fold(0.0, f64::max);
    let lo = s.iter().cloned().fold(f64::INFINITY, f64::min);
    lo / hi
}

fn lambda_of(d: &DampedMode) -> c64 {
    let w2 = (2.0 * PI * d.freq_hz).powi(2);
    c64::new(w2, w2 * d.loss_factor)
}

/// (1) A constant complex modulus: the fixed point is reached at once, and each
/// eigenvalue is a root of `det(K_e + G K_G + j eta_b K_b - lambda M)`: the smallest
/// singular value is at round-off relative to the largest, and it grows in
/// proportion when lambda is moved off by 1e-6 (so the check can fail).
#[test]
fn constant_modulus_roots_of_the_determinant() {
    let g = c64::new(1.2e6, 0.36e6);
    for name in scenarios::names() {
        for eta_b in [0.0, 0.01] {
            let s = with_modulus(
                scenarios::builtin(name).unwrap(),
                constant(g.re, 0.3),
                eta_b,
            );
            let m = model_of(s);
            let modes = m.damped_modes(4).unwrap();
            assert_eq!(modes.len(), 4);
            for (r, d) in modes.iter().enumerate() {
                assert!(
                    d.iterations <= 2,
                    "{name} mode {r}: {} iterations",
                    d.iterations
                );
                let lam = lambda_of(d);
                let at = sv_ratio(&dynamic_matrix(&m, &[g], lam));
                let off = sv_ratio(&dynamic_matrix(&m, &[g], lam * (1.0 + 1e-6)));
                println!(
                    "{name} eta_b={eta_b} mode {}: f = {:.6} Hz, eta = {:.6}, sv ratio {at:.2e} (off by 1e-6: {off:.2e})",
                    r + 1,
                    d.freq_hz,
                    d.loss_factor
                );
                assert!(
                    at < 1e-12,
                    "{name} mode {}: sigma_min/sigma_max = {at:e}",
                    r + 1
                );
                // sigma_min grows linearly with the distance to the root: a relative
                // eigenvalue error e would give at ~ (e / 1e-6) off.
                assert!(at < 3e-3 * off, "{name} mode {}: {at:e} vs {off:e}", r + 1);
            }
        }
    }
}

/// (2a) Light damping: the modal-strain-energy estimate agrees with the complex
/// eigenvalue's loss factor to first order: the relative difference is O(eta^2)
/// (measured: below 0.05 eta_v^2), far inside the O(eta) required.
#[test]
fn light_damping_mse_matches_complex_eigenvalue() {
    let mut worst: f64 = 0.0;
    for name in scenarios::names() {
        for (eta_v, eta_b) in [(1e-3, 0.0), (1e-3, 1e-3), (1e-2, 0.0)] {
            let s = with_modulus(
                scenarios::builtin(name).unwrap(),
                constant(1.2e6, eta_v),
                eta_b,
            );
            let m = model_of(s);
            for (r, d) in m.damped_modes(4).unwrap().iter().enumerate() {
                let e = rel(d.mse_loss_factor, d.loss_factor);
                println!(
                    "{name} eta_v={eta_v} eta_b={eta_b} mode {}: eta = {:.9e}, eta_mse = {:.9e}, rel diff {e:.2e}",
                    r + 1,
                    d.loss_factor,
                    d.mse_loss_factor
                );
                assert!(
                    e < eta_v * eta_v,
                    "{name} mode {}: eta {} vs mse {}",
                    r + 1,
                    d.loss_factor,
                    d.mse_loss_factor
                );
                if eta_v == 1e-3 {
                    worst = worst.max(e);
                }
            }
        }
    }
    println!("worst MSE vs complex relative difference at eta_v = 1e-3: {worst:.2e}");
}

/// (2b) Light damping: the peaks of the host's kinetic energy under the passive
/// forced response sit at the damped frequencies, to the grid's resolution.
#[test]
fn forced_response_peaks_at_damped_frequencies() {
    let eta_v = 1e-3;
    for name in scenarios::names() {
        let mut s = with_modulus(
            scenarios::builtin(name).unwrap(),
            constant(1.2e6, eta_v),
            0.0,
        );
        // An off-centre point force so that antisymmetric modes are excited too.
        s.excitation.point_forces.push(PointForce {
            at: 0.137,
            force: 1.0,
            phase_deg: 0.0,
        });
        let m = model_of(s);
        let mut ws = m.workspace();
        let v = vec![c64::new(0.0, 0.0); m.n_patches()];
        for (r, d) in m.damped_modes(3).unwrap().iter().enumerate() {
            // +-3 half-power bandwidths, step 1e-6 relative (1/1000 of the bandwidth).
            let step = 1e-6;
            let half = 3000;
            let mut best = (f64::NEG_INFINITY, 0.0);
            for i in -half..=half {
                let f = d.freq_hz * (1.0 + step * i as f64);
                let w = 2.0 * PI * f;
                m.respond(w, &mut ws).unwrap();
                let q = ws.response().amplitudes(&v);
                let ke = m.kinetic_energy(w, &q);
                if ke > best.0 {
                    best = (ke, f);
                }
            }
            let off = (best.1 - d.freq_hz) / d.freq_hz;
            println!(
                "{name} mode {}: damped {:.6} Hz, KE peak {:.6} Hz (rel {off:.1e})",
                r + 1,
                d.freq_hz,
                best.1
            );
            assert!(
                off.abs() <= 1.5 * step,
                "{name} mode {}: peak at {} Hz, damped mode at {} Hz",
                r + 1,
                best.1,
                d.freq_hz
            );
        }
    }
}

/// (3) Ordering: modes sorted by frequency; for light damping the damped
/// frequencies are the natural frequencies to O(eta^2); for the paper's modulus
/// the same modes (one per natural frequency) are found.
#[test]
fn sorted_and_close_to_natural_frequencies() {
    for name in scenarios::names() {
        let light = model_of(with_modulus(
            scenarios::builtin(name).unwrap(),
            constant(1.2e6, 1e-3),
            0.0,
        ));
        let d = light.damped_modes(6).unwrap();
        let nat = light.natural_frequencies(6).unwrap();
        assert_eq!(d.len(), nat.len());
        for (r, (dm, nm)) in d.iter().zip(&nat).enumerate() {
            let e = rel(dm.freq_hz, nm.freq_hz);
            assert!(
                e < 1e-6,
                "{name} mode {}: {} vs {} Hz",
                r + 1,
                dm.freq_hz,
                nm.freq_hz
            );
        }
        let mut two = scenarios::builtin(name)
            .unwrap()
            .with_patch_extents(&[(0.05, 0.3), (0.55, 0.9)])
            .unwrap();
        two.patches[1].viscoelastic.modulus = constant(2e6, 0.8);
        for s in [scenarios::builtin(name).unwrap(), two] {
            check_heavy(name, &model_of(s));
        }
    }
}

/// Heavy damping (the paper's modulus, or a second, lossier patch): sorted, one damped
/// mode per natural frequency, each near its own undamped mode.
fn check_heavy(name: &str, m: &Model) {
    let d = m.damped_modes(6).unwrap();
    let nat = m.natural_frequencies(6).unwrap();
    assert_eq!(d.len(), 6);
    assert!(
        d.windows(2).all(|w| w[0].freq_hz < w[1].freq_hz),
        "{name}: not sorted"
    );
    for (dm, nm) in d.iter().zip(&nat) {
        println!(
            "{name} ({} patches): damped {:.4} Hz (eta {:.5}, mse {:.5}) vs natural {:.4} Hz",
            m.n_patches(),
            dm.freq_hz,
            dm.loss_factor,
            dm.mse_loss_factor,
            nm.freq_hz
        );
        assert!(dm.loss_factor > 0.0 && dm.loss_factor < 1.0);
        assert!(dm.mse_loss_factor > 0.0 && dm.mse_loss_factor < 1.0);
        // Heavy damping shifts the frequency, but each damped mode stays near its own
        // undamped mode (well inside the gap to the next one).
        assert!(
            rel(dm.freq_hz, nm.freq_hz) < 0.1,
            "{name}: {dm:?} vs {nm:?}"
        );
    }
}

/// A bare beam with structural damping: `lambda = omega_EB^2 (1 + j eta_b)` exactly.
#[test]
fn bare_beam_structural_damping() {
    for b in Boundary::ALL {
        let mut s = scenarios::builtin("paper-ss").unwrap().bare(0.02);
        s.beam.boundary = b;
        let m = model_of(s);
        let nat = m.natural_frequencies(4).unwrap();
        for (d, n) in m.damped_modes(4).unwrap().iter().zip(&nat) {
            assert!(rel(d.freq_hz, n.freq_hz) < 1e-11, "{b:?}: {d:?} vs {n:?}");
            assert!(rel(d.loss_factor, 0.02) < 1e-10, "{b:?}: {d:?}");
            assert!(rel(d.mse_loss_factor, 0.02) < 1e-10, "{b:?}: {d:?}");
        }
    }
}

/// The closed forms of the fully covered simply supported sandwich beam.
trait ClosedForms {
    fn exact(&self, n: usize, g: c64, axial_inertia: bool) -> c64;
    fn rku(&self, n: usize, g2: c64) -> c64;
}

impl ClosedForms for Sandwich {
    /// Mode n of the fully covered, simply supported beam, `w = W sin(k x)`,
    /// `u_c = U cos(k x)`, `k = n pi / a`: with `docs/model.md` section 4's energies (per
    /// unit width, common factor a/2 dropped) the rigid `C` decouples (`int cos = 0`)
    /// and `(W, U)` obey the 2x2 pencil
    ///
    /// ```text
    /// K11 = (D_b (1 + j eta_b) + D_c) k^4 + G h_v alpha^2 k^2,  K12 = G alpha k (1 + c1),
    /// K22 = (A_b c1^2 + A_c) k^2 + G (1 + c1)^2 / h_v,
    /// M = diag(rho_b h_b + rho_c h_c + rho_v h_v, rho_b h_b c1^2 + rho_c h_c).
    /// ```
    ///
    /// Returns the flexural (smaller) root of `det(K - lambda M) = 0`.
    fn exact(&self, n: usize, g: c64, axial_inertia: bool) -> c64 {
        let k = n as f64 * PI / self.a;
        let (d_b, d_c) = (
            self.e_b * self.h_b.powi(3) / 12.0,
            self.e_c * self.h_c.powi(3) / 12.0,
        );
        let (a_b, a_c) = (self.e_b * self.h_b, self.e_c * self.h_c);
        let c1 = a_c / a_b;
        let alpha = 1.0 + (self.h_b + self.h_c) / (2.0 * self.h_v);
        let k11 = (c64::new(d_b, d_b * self.eta_b) + d_c) * k.powi(4)
            + g * self.h_v * alpha * alpha * k * k;
        let k12 = g * alpha * k * (1.0 + c1);
        let k22 = (a_b * c1 * c1 + a_c) * k * k + g * (1.0 + c1).powi(2) / self.h_v;
        let m_w = self.rho_b * self.h_b + self.rho_c * self.h_c + self.rho_v * self.h_v;
        let m_u = self.rho_b * self.h_b * c1 * c1 + self.rho_c * self.h_c;
        if !axial_inertia {
            // Static condensation of U: lambda = (k11 - k12^2 / k22) / m_w.
            return (k11 - k12 * k12 / k22) / m_w;
        }
        // m_w m_u l^2 - (k11 m_u + k22 m_w) l + (k11 k22 - k12^2) = 0; small root, stably.
        let (qa, qb, qc) = (m_w * m_u, k11 * m_u + k22 * m_w, k11 * k22 - k12 * k12);
        let mut sq = (qb * qb - 4.0 * qa * qc).sqrt();
        if (qb + sq).norm() < (qb - sq).norm() {
            sq = -sq;
        }
        2.0 * qc / (qb + sq)
    }

    /// RKU (Ross, Kerwin & Ungar 1959; Nashif, Jones & Henderson 1985, Eq. 7.x) for
    /// the simply supported beam, `lambda = k^4 EI* / m` with the textbook flexural
    /// stiffness of a three-layer beam, the viscoelastic layer's extensional modulus
    /// `E2 = 0`, shear parameter `g = G / (E3 h3 h2 k^2)`, and no axial inertia.
    fn rku(&self, n: usize, g2: c64) -> c64 {
        let k = n as f64 * PI / self.a;
        let (h1, h2, h3) = (self.h_b, self.h_v, self.h_c);
        let e1 = c64::new(self.e_b, self.e_b * self.eta_b);
        let e2 = c64::new(0.0, 0.0);
        let e3 = c64::new(self.e_c, 0.0);
        let g = g2 / (e3 * h3 * h2 * k * k);
        let h21 = (h1 + h2) / 2.0;
        let h31 = (h1 + h3) / 2.0 + h2;
        let d = (e2 * h2 * (h21 - h31 / 2.0) + g * (e2 * h2 * h21 + e3 * h3 * h31))
            / (e1 * h1 + e2 * h2 / 2.0 + g * (e1 * h1 + e2 * h2 + e3 * h3));
        let ei = e1 * h1.powi(3) / 12.0 + e2 * h2.powi(3) / 12.0 + e3 * h3.powi(3) / 12.0
            - e2 * h2 * h2 / 12.0 * (h31 - d) / (1.0 + g)
            + e1 * h1 * d * d
            + e2 * h2 * (h21 - d) * (h21 - d)
            + e3 * h3 * (h31 - d) * (h31 - d)
            - (e2 * h2 / 2.0 * (h21 - d) + e3 * h3 * (h31 - d)) * (h31 - d) / (1.0 + g);
        let m = self.rho_b * h1 + self.rho_v * h2 + self.rho_c * h3;
        ei * k.powi(4) / m
    }
}

fn full_coverage(eta_b: f64, modulus: ModulusModel) -> Scenario {
    let mut s = scenarios::builtin("paper-ss").unwrap();
    assert_eq!(s.beam.boundary, Boundary::SimplySupported);
    let mut p = Patch::paper(0.0, 1.0);
    p.viscoelastic.modulus = modulus;
    s.patches = vec![p];
    s.beam.loss_factor = eta_b;
    s
}

/// (4) The fully covered simply supported sandwich beam against the closed-form
/// 2x2 solution per mode (sixth-order sandwich theory, Mead-Markus / DiTaranto form,
/// for the energies of `docs/model.md`): the assembled bases contain the exact shapes
/// `sin(n pi x/a)` and `cos(n pi x/a)`, so acld must reproduce it to round-off.
/// Then RKU beside it (approximate: no axial inertia).
#[test]
fn full_coverage_simply_supported_closed_form_and_rku() {
    let eq24 = ModulusModel::PaperEq24(PaperEq24::ISD112);
    let cases = [
        ("Eq. 24, eta_b = 0", 0.0, eq24.clone()),
        ("Eq. 24, eta_b = 0.01", 0.01, eq24.clone()),
        ("constant 1e6 (1 + 0.5j)", 0.0, constant(1e6, 0.5)),
    ];
    let (mut worst_f, mut worst_eta) = (0.0f64, 0.0f64);
    for (label, eta_b, g) in cases {
        let s = full_coverage(eta_b, g.clone());
        let sw = Sandwich::of(&s);
        let m = model_of(s);
        let modes = m.damped_modes(5).unwrap();
        assert_eq!(modes.len(), 5);
        for (r, d) in modes.iter().enumerate() {
            let n = r + 1;
            let lam = fixed_point(&g, |gk| sw.exact(n, gk, true));
            let (f, eta) = (lam.re.sqrt() / (2.0 * PI), lam.im / lam.re);
            let (ef, ee) = (rel(d.freq_hz, f), rel(d.loss_factor, eta));
            worst_f = worst_f.max(ef);
            worst_eta = worst_eta.max(ee);
            let rku = fixed_point(&g, |gk| sw.rku(n, gk));
            let (fr, er) = (rku.re.sqrt() / (2.0 * PI), rku.im / rku.re);
            println!(
                "{label} n = {n}: acld f = {:.9} Hz eta = {:.9} (mse {:.6}) | exact f = {f:.9} eta = {eta:.9} \
                 (rel {ef:.1e}, {ee:.1e}) | RKU f = {fr:.6} eta = {er:.6} (rel {:.1e}, {:.1e})",
                d.freq_hz,
                d.loss_factor,
                d.mse_loss_factor,
                rel(d.freq_hz, fr),
                rel(d.loss_factor, er)
            );
            assert!(
                ef < 1e-8 && ee < 1e-8,
                "{label} mode {n}: {d:?} vs f {f}, eta {eta}"
            );
            if eta_b == 0.0 {
                // RKU with E2 = 0 is this model without axial inertia, exactly ...
                let still = fixed_point(&g, |gk| sw.exact(n, gk, false));
                assert!(
                    (still - rku).norm() < 1e-12 * rku.norm(),
                    "{label} mode {n}"
                );
                // ... so the two differ only by the axial inertia: 1e-5 and 1e-4 here.
                assert!(rel(d.freq_hz, fr) < 1e-4, "{label} mode {n}: RKU f {fr}");
                assert!(
                    rel(d.loss_factor, er) < 1e-3,
                    "{label} mode {n}: RKU eta {er}"
                );
            }
        }
    }
    println!("closed form vs acld, worst relative: f {worst_f:.1e}, eta {worst_eta:.1e}");
}

/// The embedded scenarios' first modes (printed for the README), with sanity checks.
#[test]
fn embedded_scenarios_table() {
    for name in scenarios::names() {
        let m = model_of(scenarios::builtin(name).unwrap());
        let modes = m.damped_modes(3).unwrap();
        assert_eq!(modes.len(), 3);
        for (r, d) in modes.iter().enumerate() {
            println!(
                "{name} mode {}: f = {:.4} Hz, eta = {:.5}, eta_mse = {:.5} ({} iterations)",
                r + 1,
                d.freq_hz,
                d.loss_factor,
                d.mse_loss_factor,
                d.iterations
            );
            assert!(d.freq_hz.is_finite() && d.loss_factor.is_finite());
        }
        let json = serde_json_like(&modes);
        assert!(json.contains("freq_hz") && json.contains("mse_loss_factor"));
    }
}

/// Field names as serialized (via the TOML serializer, already a dependency).
fn serde_json_like(modes: &[DampedMode]) -> String {
    #[derive(serde::Serialize)]
    struct Wrap<'a> {
        damped_modes: &'a [DampedMode],
    }
    toml::to_string(&Wrap {
        damped_modes: modes,
    })
    .unwrap()
}
