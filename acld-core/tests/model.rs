//! Model-level checks against closed forms and independent balances.

use acld_core::{c64, scenarios, Beam, Boundary, Layout, Model, Patch, Scenario};
use acld_testkit::Rng;
use std::f64::consts::PI;

/// The scenario as these tests were written for it: the assumed modes, and cubic
/// elements where `FiniteElements` is built on it (the defaults before issue 15).
fn pre15(mut s: acld_core::Scenario) -> acld_core::Scenario {
    s.discretization.method = acld_core::layout::Method::Modes;
    s.discretization.order = 3;
    s
}

fn model(name: &str) -> Model {
    Model::new(&Layout::new(pre15(scenarios::builtin(name).unwrap())).unwrap()).unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

/// Time-averaged power in (pressure + piezo) equals the power dissipated in the
/// viscoelastic layers plus the host, to 1e-9, at any frequency and voltage. This
/// checks mass, stiffness, forcing and dissipation together.
#[test]
fn energy_balance_any_frequency_and_voltage() {
    let mut rng = Rng::new(7);
    for name in scenarios::names() {
        for eta_b in [0.0, 0.02] {
            let mut s = pre15(scenarios::builtin(name).unwrap());
            s.beam.loss_factor = eta_b;
            s.excitation
                .point_forces
                .push(acld_core::layout::PointForce {
                    at: 0.83,
                    force: 0.01,
                    phase_deg: 30.0,
                });
            let m = Model::new(&Layout::new(s).unwrap()).unwrap();
            let mut ws = m.workspace();
            for &f in &[3.0, 25.0, 79.0, 151.0, 420.0, 733.0, 999.5] {
                m.respond(2.0 * PI * f, &mut ws).unwrap();
                for _ in 0..4 {
                    let v = vec![rng.csquare(10.0)];
                    let q = ws.response().amplitudes(&v);
                    let pin = m.input_power(ws.response(), &v, &q);
                    let pd = m.dissipated_power(ws.response(), &q);
                    assert!(pd > 0.0);
                    assert!(
                        rel(pin, pd) < 1e-9,
                        "{name} eta_b={eta_b} f={f}: in {pin:e} vs dissipated {pd:e}"
                    );
                }
            }
        }
    }
}

/// The pencil reproduces the dissipated and reference energies computed from q directly.
#[test]
fn pencil_matches_direct_energies() {
    let m = model("paper-ss");
    let mut ws = m.workspace();
    let mut rng = Rng::new(3);
    for &f in &[40.0, 80.0, 300.0] {
        m.respond(2.0 * PI * f, &mut ws).unwrap();
        let v = vec![rng.csquare(5.0)];
        let q = ws.response().amplitudes(&v);
        let (dw, u) = ws.problem().energies(&v);
        let dw_direct: f64 = m.dissipation_per_patch(ws.response(), &q).iter().sum();
        assert!(rel(dw, dw_direct) < 1e-12 && rel(u, m.reference_energy(&q)) < 1e-12);
        assert!(
            rel(
                ws.problem().loss_factor(&v),
                m.loss_factor(ws.response(), &q)
            ) < 1e-12
        );
    }
}

/// Assembled blocks against their closed forms: host bending and mass (orthogonal
/// modes), the axial stiffness and mass of the cosine basis, the rigid shear term.
#[test]
fn assembled_blocks_match_closed_forms() {
    for name in scenarios::names() {
        let m = model(name);
        let s = m.layout().scenario().clone();
        let (a, b, hb, eb, rb) = (
            s.beam.length,
            s.beam.width,
            s.beam.thickness,
            s.beam.youngs_modulus,
            s.beam.density,
        );
        let d_b = eb * hb.powi(3) / 12.0;
        let modes = m.modes();
        for i in 0..m.n_flexural() {
            for j in 0..m.n_flexural() {
                let kb = m.bending()[(i, j)];
                let expect = if i == j {
                    b * d_b * modes.beta(i).powi(4) * modes.norm_sq(i) / a.powi(3)
                } else {
                    0.0
                };
                let scale = b * d_b * modes.beta(i).powi(2) * modes.beta(j).powi(2) / a.powi(3);
                assert!((kb - expect).abs() < 1e-10 * scale, "{name} K_b[{i},{j}]");
            }
        }
        let p = &s.patches[0];
        let c = &m.patch_constants()[0];
        let len = a * (p.end - p.start);
        let a_b = eb * hb;
        let a_c = p.piezo.youngs_modulus * p.piezo.thickness;
        for i in 0..m.n_longitudinal() {
            let r = m.axial_index(0, i);
            let n = (i + 1) as f64;
            let k_expect = b * (a_b * c.c1 * c.c1 + a_c) * (n * PI / len).powi(2) * len / 2.0;
            assert!(
                rel(m.stiffness()[(r, r)], k_expect) < 1e-12,
                "{name} axial K[{i}]"
            );
            let m_expect =
                b * (rb * hb * c.c1 * c.c1 + p.piezo.density * p.piezo.thickness) * len / 2.0;
            assert!(
                rel(m.mass()[(r, r)], m_expect) < 1e-12,
                "{name} axial M[{i}]"
            );
        }
        let rc = m.rigid_index(0);
        let hv = p.viscoelastic.thickness;
        let kg_cc = b * hv * ((1.0 + c.c1) / hv).powi(2) * len;
        assert!(
            rel(m.shear()[0][(rc, rc)], kg_cc) < 1e-12,
            "{name} K_G[C,C]"
        );
        assert!((c.alpha - (1.0 + (hb + p.piezo.thickness) / (2.0 * hv))).abs() < 1e-15);
    }
}

/// Euler-Bernoulli closed form for the bare beam: f_m = beta_m^2 / (2 pi a^2) sqrt(E I / rho A).
#[test]
fn bare_beam_natural_frequencies_are_euler_bernoulli() {
    for boundary in [
        Boundary::SimplySupported,
        Boundary::Clamped,
        Boundary::Cantilever,
    ] {
        let mut s = pre15(scenarios::builtin("paper-ss").unwrap());
        s.beam = Beam::paper(boundary);
        s.patches.clear();
        let m = Model::new(&Layout::new(s.clone()).unwrap()).unwrap();
        let modes = m.natural_frequencies(8).unwrap();
        let ei = s.beam.youngs_modulus * s.beam.thickness.powi(3) / 12.0;
        let rho_a = s.beam.density * s.beam.thickness;
        for (i, md) in modes.iter().enumerate() {
            let f = m.modes().beta(i).powi(2) / (2.0 * PI * s.beam.length.powi(2))
                * (ei / rho_a).sqrt();
            assert!(
                rel(md.freq_hz, f) < 1e-10,
                "{boundary:?} mode {}: {} vs {f}",
                i + 1,
                md.freq_hz
            );
        }
    }
}

/// Natural frequencies and loss factors change less than 0.5% from N = 12 to N = 24.
#[test]
fn mode_count_convergence() {
    for name in scenarios::names() {
        let base = pre15(scenarios::builtin(name).unwrap());
        let build = |n: usize| {
            let mut s = base.clone();
            s.modes.flexural = n;
            s.modes.longitudinal = n;
            Model::new(&Layout::new(s).unwrap()).unwrap()
        };
        let (m12, m24) = (build(12), build(24));
        let f12 = m12.natural_frequencies(3).unwrap();
        let f24 = m24.natural_frequencies(3).unwrap();
        for (a, b) in f12.iter().zip(&f24) {
            assert!(
                rel(a.freq_hz, b.freq_hz) < 5e-3,
                "{name}: {} vs {}",
                a.freq_hz,
                b.freq_hz
            );
        }
        for &f in &[30.0, 80.0, 200.0, 700.0] {
            let (p12, p24) = (
                m12.control_problem(2.0 * PI * f).unwrap(),
                m24.control_problem(2.0 * PI * f).unwrap(),
            );
            let (e12, e24) = (
                p12.loss_factor(&[c64::new(0.0, 0.0)]),
                p24.loss_factor(&[c64::new(0.0, 0.0)]),
            );
            assert!(
                rel(e12, e24) < 5e-3,
                "{name} passive eta at {f} Hz: {e12} vs {e24}"
            );
        }
    }
}

/// Results do not depend on the order in which patches are given.
#[test]
fn patch_order_does_not_matter() {
    let mut s = pre15(scenarios::builtin("paper-clamped").unwrap());
    s.patches = vec![Patch::paper(0.05, 0.25), Patch::paper(0.55, 0.8)];
    let mut r = s.clone();
    r.patches.reverse();
    let (a, b) = (
        Model::new(&Layout::new(s).unwrap()).unwrap(),
        Model::new(&Layout::new(r).unwrap()).unwrap(),
    );
    let v = [c64::new(1.5, -0.3), c64::new(-0.7, 2.0)];
    for &f in &[50.0, 333.0] {
        let (pa, pb) = (
            a.control_problem(2.0 * PI * f).unwrap(),
            b.control_problem(2.0 * PI * f).unwrap(),
        );
        let (ea, eb) = (pa.loss_factor(&v), pb.loss_factor(&[v[1], v[0]]));
        assert!(rel(ea, eb) < 1e-12, "{ea} vs {eb}");
    }
}

/// Bad input is refused naming the field and the allowed range.
#[test]
fn invalid_inputs_name_the_field() {
    let base = pre15(scenarios::builtin("paper-ss").unwrap());
    let check = |mutate: &dyn Fn(&mut Scenario), field: &str| {
        let mut s = base.clone();
        mutate(&mut s);
        let e = Layout::new(s).unwrap_err().to_string();
        assert!(e.contains(field) && e.contains("allowed"), "{e}");
    };
    check(&|s| s.beam.thickness = -1.0, "beam.thickness");
    check(&|s| s.beam.length = f64::NAN, "beam.length");
    check(&|s| s.patches[0].end = 1.2, "patch[1].end");
    check(&|s| s.patches[0].start = 0.8, "patch[1].end");
    check(
        &|s| s.patches[0].viscoelastic.thickness = 0.0,
        "patch[1].viscoelastic.thickness",
    );
    check(&|s| s.modes.flexural = 0, "modes.flexural");
    check(&|s| s.modes.longitudinal = 1000, "modes.longitudinal");
    check(
        &|s| s.patches.push(Patch::paper(0.6, 0.9)),
        "must not overlap",
    );
    check(
        &|s| s.patches[0].max_voltage = Some(-1.0),
        "patch[1].max_voltage",
    );
    let e = Scenario::from_toml_str("[beam]\nboundary = \"pinned\"\n")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("pinned") && e.contains("simply-supported"),
        "{e}"
    );
    let e = Scenario::from_toml_str("[beam\n").unwrap_err().to_string();
    assert!(e.contains("line 1"), "{e}");
    assert!(scenarios::builtin("nope")
        .unwrap_err()
        .to_string()
        .contains("paper-ss"));
}

/// Every embedded scenario round-trips through TOML.
#[test]
fn scenarios_round_trip() {
    for name in scenarios::names() {
        let s = pre15(scenarios::builtin(name).unwrap());
        let back = Scenario::from_toml_str(&s.to_toml_string().unwrap()).unwrap();
        assert_eq!(s, back);
    }
}

/// The transfer matrix solves the dynamics: `Z T = [g_1 .. g_n | f_ext]` with `Z`
/// built here from the public matrices in plain complex arithmetic (Eq. 15), to a
/// row-wise backward error of 1e-11 (measured: 3e-13; a 1e-9 error in `M` gives 4e-10), on 0 to 4 patches (both LU paths and the modal one),
/// with and without host damping. The energy balance checks only `Im Z`; this
/// checks the real part too.
#[test]
fn transfer_solves_the_assembled_dynamics() {
    let layouts = [
        vec![],
        vec![Patch::paper(0.3, 0.6)],
        vec![Patch::paper(0.05, 0.25), Patch::paper(0.55, 0.8)],
        vec![
            Patch::paper(0.05, 0.2),
            Patch::paper(0.3, 0.45),
            Patch::paper(0.6, 0.9),
        ],
        vec![
            Patch::paper(0.02, 0.2),
            Patch::paper(0.25, 0.45),
            Patch::paper(0.5, 0.7),
            Patch::paper(0.75, 0.95),
        ],
    ];
    let mut largest = (0.0f64, String::new());
    for name in scenarios::names() {
        for patches in &layouts {
            for eta_b in [0.0, 0.01] {
                let mut s = pre15(scenarios::builtin(name).unwrap());
                s.patches = patches.clone();
                s.beam.loss_factor = eta_b;
                if patches.is_empty() && eta_b == 0.0 {
                    continue; // an undamped bare beam is singular at its resonances only
                }
                let m = Model::new(&Layout::new(s).unwrap()).unwrap();
                let mut ws = m.workspace();
                for &f in &[2.0, 37.0, 151.0, 640.0, 999.5] {
                    let omega = 2.0 * PI * f;
                    m.respond(omega, &mut ws).unwrap();
                    let t = &ws.response().transfer;
                    let n = m.n_dof();
                    let g: Vec<c64> = m.moduli_at(omega).collect();
                    let z = |i: usize, j: usize| {
                        let mut z = c64::new(
                            m.stiffness()[(i, j)] - omega * omega * m.mass()[(i, j)],
                            eta_b * m.bending()[(i, j)],
                        );
                        for (k, kg) in m.shear().iter().enumerate() {
                            z += g[k] * kg[(i, j)];
                        }
                        z
                    };
                    // Backward error row by row (each row scaled by its own norm): the
                    // soft flexural rows must be solved as well as the stiff shear rows.
                    let mut backward = 0.0f64;
                    for c in 0..=patches.len() {
                        let t_max = (0..n).map(|j| t[(j, c)].norm()).fold(0.0, f64::max);
                        for i in 0..n {
                            let rhs = if c < patches.len() {
                                c64::new(m.control_forces()[c][i], 0.0)
                            } else {
                                m.load()[i]
                            };
                            let (mut zt, mut z_row) = (-rhs, 0.0);
                            for j in 0..n {
                                zt += z(i, j) * t[(j, c)];
                                z_row += z(i, j).norm();
                            }
                            backward = backward.max(zt.norm() / (z_row * t_max + rhs.norm()));
                        }
                    }
                    if backward > largest.0 {
                        let case =
                            format!("{name}, {} patches, eta_b {eta_b}, {f} Hz", patches.len());
                        largest = (backward, case);
                    }
                }
            }
        }
    }
    assert!(
        largest.0 < 1e-11,
        "largest backward error {:e} at {}",
        largest.0,
        largest.1
    );
}
