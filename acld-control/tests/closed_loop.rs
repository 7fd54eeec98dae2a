//! Closed-loop analysis against independent computations.

use acld_control::analysis::closed_loop_response;
use acld_control::{ClosedLoop, Feedback, HostDamping, PoleKind, Sensor};
use acld_core::{scenarios, Layout};
use faer::Mat;
use num_complex::Complex64 as c64;
use std::f64::consts::PI;

fn closed_loop(
    name: &str,
    sensor: Sensor,
    kp: f64,
    kd: f64,
    modes: Option<(usize, usize)>,
) -> ClosedLoop {
    let mut s = scenarios::builtin(name).unwrap();
    // On the assumed modes (closed forms and modal checks; the default is the elements).
    s.discretization.method = acld_core::layout::Method::Modes;
    if let Some((f, l)) = modes {
        s.modes.flexural = f;
        s.modes.longitudinal = l;
    }
    let np = s.patches.len();
    ClosedLoop::new(
        &Layout::new(s).unwrap(),
        Feedback::common(np, sensor, kp, kd),
        HostDamping::Reject,
    )
    .unwrap()
}

/// `Z_cl(s) = K_e + sum G(s) K_G + s^2 M + sum_k C_k(s) g_k c_k^T`, in the frequency
/// domain with G evaluated at the complex s (no state space).
fn characteristic(cl: &ClosedLoop, s: c64, gain: f64) -> Mat<c64> {
    let m = &cl.ghm_model;
    let n = m.n_dof();
    let moduli: Vec<c64> = cl
        .realization
        .moduli
        .iter()
        .map(|g| g.at_laplace(s))
        .collect();
    let rows = cl.sensor_rows();
    Mat::from_fn(n, n, |i, j| {
        let mut v = c64::new(m.stiffness()[(i, j)], 0.0) + s * s * m.mass()[(i, j)];
        for (k, g) in moduli.iter().enumerate() {
            v += g * m.shear()[k][(i, j)];
            v += gain * cl.feedback.controller(k, s) * m.control_forces()[k][i] * rows[k][j];
        }
        v
    })
}

/// Smallest singular value over the largest: 0 at a root of det Z_cl.
fn singularity(z: &Mat<c64>) -> f64 {
    let sv = z.singular_values().unwrap();
    sv[sv.len() - 1] / sv[0]
}

#[test]
fn poles_are_roots_of_the_frequency_domain_characteristic_equation() {
    // A one-flexural-mode model (N5 = 1, N3 = 1: a 3 x 3 characteristic matrix), then
    // the paper beams, with velocity and displacement feedback and a low-pass.
    let cases = [
        (
            "paper-cantilever",
            Sensor::Point { xi: 1.0 },
            0.0,
            200.0,
            Some((1, 1)),
            None,
        ),
        (
            "paper-cantilever",
            Sensor::Point { xi: 1.0 },
            3e5,
            0.0,
            None,
            None,
        ),
        (
            "paper-ss",
            Sensor::Point { xi: 0.5 },
            -1.2e6,
            0.0,
            None,
            None,
        ),
        (
            "paper-clamped",
            Sensor::Extension { patch: 0 },
            0.0,
            -2e5,
            None,
            Some(2000.0),
        ),
        (
            "paper-ss",
            Sensor::SlopeDifference { patch: 0 },
            50.0,
            0.1,
            None,
            Some(500.0),
        ),
    ];
    for (name, sensor, kp, kd, modes, cutoff) in cases {
        let mut cl = closed_loop(name, sensor, kp, kd, modes);
        cl.feedback.cutoff_hz = cutoff;
        let poles = cl.poles(1.0).unwrap();
        let mut checked = 0;
        for p in poles
            .iter()
            .filter(|p| p.kind == PoleKind::Flexural)
            .take(4)
        {
            let s = c64::new(p.re, p.im);
            let at = singularity(&characteristic(&cl, s, 1.0));
            // Away from the pole by 1e-4 of its decay rate the matrix is clearly regular.
            let off = singularity(&characteristic(
                &cl,
                s + c64::new(0.0, 0.05 * p.re.abs()),
                1.0,
            ));
            assert!(
                at < 1e-9 && off > 1e3 * at,
                "{name} {sensor:?}: pole {s}: {at:e} vs {off:e}"
            );
            checked += 1;
        }
        assert!(checked >= 1, "{name}: no flexural pole");
    }
}

#[test]
fn one_mode_velocity_feedback_closed_form() {
    // N5 = 1, N3 = 1 (a 3 x 3 characteristic matrix): the first-order shift of the
    // flexural root of det Z(s) under velocity feedback KD s g c^T is, with phi the null
    // vector of the complex-symmetric Z(s0), dlambda/dKD = -s0 (phi^T g)(c^T phi) /
    // (phi^T Z'(s0) phi); the state-space poles at KD = +-0.1 give it by central
    // differences.
    let cl = closed_loop(
        "paper-cantilever",
        Sensor::Point { xi: 1.0 },
        0.0,
        1.0,
        Some((1, 1)),
    );
    let flex = |g: f64| {
        *cl.poles(g)
            .unwrap()
            .iter()
            .find(|p| p.kind == PoleKind::Flexural)
            .unwrap()
    };
    let p0 = flex(0.0);
    let s0 = c64::new(p0.re, p0.im);
    // First-order perturbation of the root of det Z(s): ds/dKD = -(psi^T s g c^T phi) / (psi^T Z'(s) phi),
    // psi, phi the left and right null vectors of Z(s0) (complex symmetric: psi = phi).
    let z = characteristic(&cl, s0, 0.0);
    let svd = z.svd().unwrap();
    let n = z.nrows();
    let phi: Vec<c64> = (0..n).map(|i| svd.V()[(i, n - 1)]).collect();
    let h = 1e-6 * s0.norm();
    let dz = (characteristic(&cl, s0 + h, 0.0) - characteristic(&cl, s0 - h, 0.0))
        * faer::Scale(c64::new(0.5 / h, 0.0));
    let g = &cl.ghm_model.control_forces()[0];
    let c = &cl.sensor_rows()[0];
    let mut num = c64::new(0.0, 0.0);
    let mut den = c64::new(0.0, 0.0);
    let (mut gp, mut cp) = (c64::new(0.0, 0.0), c64::new(0.0, 0.0));
    for i in 0..n {
        gp += phi[i] * g[i];
        cp += phi[i] * c[i];
        for j in 0..n {
            den += phi[i] * dz[(i, j)] * phi[j];
        }
    }
    num += s0 * gp * cp;
    let predicted = -num / den;
    let kd = 1e-1;
    let (p1, p2) = (flex(kd), flex(-kd));
    let measured = (c64::new(p1.re, p1.im) - c64::new(p2.re, p2.im)) / (2.0 * kd);
    assert!(
        (measured - predicted).norm() < 1e-6 * predicted.norm(),
        "{measured} vs {predicted}"
    );
}

#[test]
fn flexural_poles_match_the_closed_loop_frf_peaks() {
    // Displacement feedback on the cantilever: the closed-loop tip velocity (frequency
    // domain, GHM modulus) peaks at |lambda| of each well-separated flexural pole, to
    // within the loss factor squared.
    let cl = closed_loop(
        "paper-cantilever",
        Sensor::Point { xi: 1.0 },
        3e5,
        0.0,
        None,
    );
    let modes = cl.modes(1.0).unwrap();
    let mut ws = cl.ghm_model.workspace();
    for m in modes.iter().take(3) {
        let f0 = m.freq_hz;
        let vel = |f: f64, ws: &mut acld_core::Workspace| {
            let w = 2.0 * PI * f;
            let (q, _) =
                closed_loop_response(&cl.ghm_model, cl.sensor_rows(), &cl.feedback, w, ws).unwrap();
            w * cl.ghm_model.displacement(&q, 1.0).norm()
        };
        // Golden-section search for the peak in +-3 loss factors.
        let (mut a, mut b) = (
            f0 * (1.0 - 1.5 * m.loss_factor),
            f0 * (1.0 + 1.5 * m.loss_factor),
        );
        let r = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..80 {
            let (x1, x2) = (b - r * (b - a), a + r * (b - a));
            if vel(x1, &mut ws) > vel(x2, &mut ws) {
                b = x2;
            } else {
                a = x1;
            }
        }
        let peak = 0.5 * (a + b);
        let rel = (peak / f0 - 1.0).abs();
        eprintln!(
            "pole {f0:.4} Hz (eta {:.4}), FRF peak {peak:.4} Hz, relative {rel:.2e}",
            m.loss_factor
        );
        assert!(rel < 0.1 * m.loss_factor, "{f0} vs {peak}");
    }
}

#[test]
fn nyquist_verdict_equals_pole_verdict_across_the_boundary() {
    for (name, xi, kp, kd, gains) in [
        (
            "paper-cantilever",
            1.0,
            0.0,
            1.0,
            vec![-60.0, -30.0, -12.0, -5.0, -1.0, 1.0, 5.0, 12.0, 30.0, 60.0],
        ),
        (
            "paper-cantilever",
            1.0,
            1e5,
            0.0,
            vec![-10.0, -4.0, -2.0, 1.0, 3.0, 10.0, 20.0, 40.0],
        ),
        (
            "paper-ss",
            0.5,
            1e5,
            0.0,
            vec![-800.0, -100.0, -12.0, -1.0, 1.0, 5.0, 9.0, 15.0, 40.0],
        ),
    ] {
        let mut verdicts = Vec::new();
        for g in gains {
            let cl = closed_loop(name, Sensor::Point { xi }, g * kp, g * kd, None);
            let unstable = cl
                .eigenvalues(1.0)
                .unwrap()
                .iter()
                .filter(|l| l.re > 0.0)
                .count() as i64;
            let m = cl.margins().unwrap();
            assert_eq!(
                m.nyquist_unstable,
                unstable,
                "{name} KP {} KD {}",
                g * kp,
                g * kd
            );
            verdicts.push(unstable == 0);
        }
        assert!(
            verdicts.contains(&true) && verdicts.contains(&false),
            "{name}: the sweep must cross the boundary: {verdicts:?}"
        );
    }
}

#[test]
fn gain_margin_is_where_the_poles_cross() {
    let cl = closed_loop(
        "paper-cantilever",
        Sensor::Point { xi: 1.0 },
        3e5,
        0.0,
        None,
    );
    let gm = cl
        .margins()
        .unwrap()
        .gain_margin_db
        .expect("the loop crosses");
    let g = 10f64.powf(gm / 20.0);
    assert!(cl.max_real_part(g * 0.999).unwrap() < 0.0);
    assert!(cl.max_real_part(g * 1.001).unwrap() > 0.0);
}

#[test]
fn zero_gain_modes_agree_with_damped_modes_to_second_order() {
    for name in ["paper-ss", "paper-clamped", "paper-cantilever"] {
        let cl = closed_loop(name, Sensor::Point { xi: 0.5 }, 0.0, 0.0, None);
        let ss = cl.modes(0.0).unwrap();
        let fd = cl.ghm_model.damped_modes(4).unwrap();
        for (a, b) in ss.iter().zip(&fd) {
            let eta = b.loss_factor;
            let df = (a.freq_hz / b.freq_hz - 1.0).abs();
            let de = (a.loss_factor - eta).abs();
            eprintln!("{name}: {:.4} Hz eta {:.5} (state space) vs {:.4} Hz eta {:.5} (damped modes): df/f {df:.1e}, d eta {de:.1e}, eta^2 {:.1e}", a.freq_hz, a.loss_factor, b.freq_hz, eta, eta * eta);
            assert!(df < eta * eta && de < eta * eta, "{name}");
        }
    }
}

#[test]
fn a_temperature_shifted_ghm_is_realized_at_its_temperature() {
    // G(w, T) = G_base(w a_T): the realization must put the mini-oscillators at W_i / a_T.
    // Checked two ways against the shifted modulus itself (the core's a_T, no scaled
    // GHM): every flexural pole is a root of the characteristic matrix with
    // G_base(s a_T) at the complex pole, and the realized model's closed-loop response
    // equals the frequency-domain solve of the shifted modulus.
    use acld_core::temperature::{Arrhenius, TemperatureShift, Wlf};
    use acld_core::viscoelastic::ModulusModel;
    let shifts = [
        (
            TemperatureShift::Wlf(Wlf {
                c1: 8.86,
                c2: 101.6,
                t_ref_c: 20.0,
            }),
            32.0,
        ),
        (
            TemperatureShift::Arrhenius(Arrhenius {
                activation_energy_j_mol: 2.0e5,
                t_ref_c: 20.0,
            }),
            12.0,
        ),
    ];
    for (shift, t_c) in shifts {
        let mut s = scenarios::builtin("paper-ss").unwrap();
        s.discretization.method = acld_core::layout::Method::Modes;
        let base = match &s.patches[0].viscoelastic.modulus {
            ModulusModel::PaperEq24(p) => acld_core::viscoelastic::Ghm::from_eq24(p),
            other => panic!("paper-ss's modulus is {other:?}"),
        };
        s.patches[0].viscoelastic.modulus =
            ModulusModel::Ghm(base.clone()).with_shift(shift).unwrap();
        let s = s.with_temperature(t_c);
        let a_t = s.patches[0]
            .viscoelastic
            .modulus
            .shift_factor(Some(t_c), "temperature_c")
            .unwrap();
        assert!((a_t - 1.0).abs() > 0.5, "a real shift: a_T = {a_t}");
        let layout = Layout::new(s).unwrap();
        let cl = ClosedLoop::new(
            &layout,
            Feedback::common(1, Sensor::Point { xi: 0.5 }, -1.2e6, 0.0),
            HostDamping::Reject,
        )
        .unwrap();
        let m = &cl.ghm_model;
        let n = m.n_dof();
        let rows = cl.sensor_rows();
        let z = |s: c64| -> Mat<c64> {
            let g = base.at_laplace(s * a_t);
            Mat::from_fn(n, n, |i, j| {
                c64::new(m.stiffness()[(i, j)], 0.0)
                    + s * s * m.mass()[(i, j)]
                    + g * m.shear()[0][(i, j)]
                    + cl.feedback.controller(0, s) * m.control_forces()[0][i] * rows[0][j]
            })
        };
        let poles = cl.poles(1.0).unwrap();
        let flexural: Vec<_> = poles
            .iter()
            .filter(|p| p.kind == PoleKind::Flexural)
            .take(4)
            .collect();
        assert!(!flexural.is_empty());
        for p in flexural {
            let s = c64::new(p.re, p.im);
            let at = singularity(&z(s));
            let off = singularity(&z(s + c64::new(0.0, 0.05 * p.re.abs())));
            assert!(
                at < 1e-9 && off > 1e3 * at,
                "{shift:?}: pole {s}: {at:e} vs {off:e}"
            );
        }
        // The frequency domain: the scenario's own (shifted) modulus against the realized.
        let mut ws = cl.model.workspace();
        let mut gws = cl.ghm_model.workspace();
        for f in [20.0, 63.0, 300.0, 2000.0] {
            let w = 2.0 * PI * f;
            let (q, v) = closed_loop_response(&cl.model, rows, &cl.feedback, w, &mut ws).unwrap();
            let (gq, gv) =
                closed_loop_response(&cl.ghm_model, rows, &cl.feedback, w, &mut gws).unwrap();
            let rel = (v[0] - gv[0]).norm() / v[0].norm();
            let qrel = q
                .iter()
                .zip(&gq)
                .map(|(a, b)| (a - b).norm())
                .fold(0.0, f64::max)
                / q.iter().map(|a| a.norm()).fold(0.0, f64::max);
            assert!(
                rel < 1e-10 && qrel < 1e-10,
                "{shift:?} at {f} Hz: {rel:e} {qrel:e}"
            );
        }
    }
}
