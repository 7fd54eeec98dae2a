//! The rounding-aware stability rule ([`Stability`]) that every caller uses: a
//! lossless model's poles lie on the axis and are undamped, not unstable; a pole
//! moved slightly right of the axis is unstable, slightly left stable.

use acld_control::{ClosedLoop, Feedback, HostDamping, Sensor, Stability};
use acld_core::layout::Method;
use acld_core::{scenarios, Layout};
use faer::Mat;
use num_complex::Complex64 as c64;

fn closed_loop(name: &str, method: Method, kp: f64, kd: f64) -> ClosedLoop {
    let mut s = scenarios::builtin(name).unwrap();
    s.discretization.method = method;
    let np = s.patches.len();
    ClosedLoop::new(
        &Layout::new(s).unwrap(),
        Feedback::common(np, Sensor::Point { xi: 1.0 }, kp, kd),
        HostDamping::Reject,
    )
    .unwrap()
}

/// The realization's state matrix with its dissipation removed: `A = [[0, N], [-N^T,
/// 0]]` is skew-symmetric, so every eigenvalue is imaginary (the undamped modes of
/// the GHM model with the mini-oscillators' dampers locked open), plus `sigma I`.
fn lossless_shifted(cl: &ClosedLoop, sigma: f64) -> Mat<f64> {
    let a = &cl.realization.a;
    let n2 = a.nrows() / 2;
    Mat::from_fn(a.nrows(), a.ncols(), |i, j| {
        let v = if i >= n2 && j >= n2 { 0.0 } else { a[(i, j)] };
        v + if i == j { sigma } else { 0.0 }
    })
}

fn eig(a: &Mat<f64>) -> Vec<c64> {
    a.eigenvalues().unwrap()
}

#[test]
fn a_lossless_model_is_undamped_not_unstable() {
    let cl = closed_loop("paper-cantilever", Method::Modes, 0.0, 0.0);
    let a = lossless_shifted(&cl, 0.0);
    let poles = eig(&a);
    let top = poles.iter().fold(0.0f64, |m, l| m.max(l.norm()));
    let v = Stability::of(poles.iter().copied());
    eprintln!(
        "lossless: {} states, largest |lambda| {top:.3e}, largest Re {:.3e}, rounding {:.3e}",
        poles.len(),
        v.max_real_part,
        v.rounding
    );
    // Every pole is on the axis to rounding: half of them (Im >= 0) are listed.
    assert!(v.stable, "{v:?}");
    assert!(v.marginal());
    assert_eq!(v.unstable, 0);
    assert_eq!(v.undamped.len(), poles.len() / 2);
    // The skew-symmetric A's eigenvalues are imaginary to eps |A|: the rule's rounding
    // (1e-13 max |lambda|) covers them with room, and does not cover much more.
    assert!(v.max_real_part.abs() < 1e-2 * v.rounding, "{v:?}");
}

#[test]
fn slightly_unstable_and_slightly_stable_poles() {
    let cl = closed_loop("paper-cantilever", Method::Modes, 0.0, 0.0);
    let top = eig(&lossless_shifted(&cl, 0.0))
        .iter()
        .fold(0.0f64, |m, l| m.max(l.norm()));
    // 1e-11 of the largest |lambda|: 100 times the rounding, far below any physical
    // damping.
    let sigma = 1e-11 * top;
    let up = Stability::of(eig(&lossless_shifted(&cl, sigma)));
    assert!(!up.stable, "{up:?}");
    assert_eq!(up.unstable, cl.realization.n_states());
    assert!(up.undamped.is_empty());
    assert!(up.is_unstable(sigma) && !up.is_unstable(0.0));
    let down = Stability::of(eig(&lossless_shifted(&cl, -sigma)));
    assert!(down.stable && !down.marginal(), "{down:?}");
    assert!(down.undamped.is_empty());
    assert!((down.max_real_part + sigma).abs() < 1e-2 * sigma);
}

#[test]
fn the_damped_realization_has_no_undamped_pole_on_the_modes() {
    // Every mode of the assumed modes shears the core: all damped, stable.
    let cl = closed_loop("paper-cantilever", Method::Modes, 0.0, 0.0);
    let v = cl.stability(0.0).unwrap();
    assert!(
        v.stable && v.undamped.is_empty() && v.max_real_part < 0.0,
        "{v:?}"
    );
    assert_eq!(cl.is_stable(0.0).unwrap(), v.stable);
    assert_eq!(cl.open_loop_unstable(), 0);
}

#[test]
fn the_default_elements_keep_the_issue_verdicts() {
    // Displacement feedback KP = +3e5 V/m from the cantilever tip: stable (the
    // independent FE model: 29.995 Hz, eta 0.0891); the mesh's modes in the bare host
    // (eta_b = 0, no core there) are undamped and do not decide it.
    let cl = closed_loop("paper-cantilever", Method::Elements, 3e5, 0.0);
    let v = cl.stability(1.0).unwrap();
    assert!(v.stable, "{v:?}");
    let first = cl.modes(1.0).unwrap()[0];
    assert!((first.freq_hz - 29.995).abs() < 0.01, "{first:?}");
    assert!((first.loss_factor - 0.0891).abs() < 5e-4, "{first:?}");
    // Rate feedback from the point sensor: unstable at small gains of either sign on
    // the elements; the truncated modes 12/12 call the same gains stable.
    for kd in [1.0, -1.0] {
        let el = closed_loop("paper-cantilever", Method::Elements, 0.0, kd);
        assert!(!el.is_stable(1.0).unwrap(), "elements, KD {kd}");
        let modes = closed_loop("paper-cantilever", Method::Modes, 0.0, kd);
        assert!(modes.is_stable(1.0).unwrap(), "modes, KD {kd}");
    }
}

/// A beam's patches each fed back from its own extension with rate gain `kd`.
fn extension_loops(
    name: &str,
    method: Method,
    spans: Option<&[(f64, f64)]>,
    kd: f64,
) -> ClosedLoop {
    let mut s = scenarios::builtin(name).unwrap();
    s.discretization.method = method;
    if let Some(spans) = spans {
        let first = s.patches[0].clone();
        s.patches = spans
            .iter()
            .map(|&(a, b)| {
                let mut p = first.clone();
                p.start = a;
                p.end = b;
                p
            })
            .collect();
    }
    let np = s.patches.len();
    let fb = Feedback {
        loops: (0..np)
            .map(|patch| acld_control::PatchLoop {
                sensor: Sensor::Extension { patch },
                kp: 0.0,
                kd,
                rational: None,
            })
            .collect(),
        cutoff_hz: None,
    };
    ClosedLoop::new(&Layout::new(s).unwrap(), fb, HostDamping::Reject).unwrap()
}

#[test]
fn collocated_extension_rate_feedback_is_dissipative() {
    // Rate feedback from the patch's own extension is collocated with its actuation
    // (c = g / (b A_c d31 / h_c)): G(j w) = j w c^T T(j w) has a real part of one sign
    // at every frequency (the structure is passive: Im Z(w) >= 0), so the loop
    // KD G(j w) of the right sign stays in the right half-plane and no gain of that
    // sign destabilizes any pole, mesh modes included.
    for (name, method) in [
        ("paper-ss", Method::Elements),
        ("paper-cantilever", Method::Elements),
        ("paper-clamped", Method::Elements),
        ("paper-ss", Method::Modes),
    ] {
        let cl = extension_loops(name, method, None, 1.0);
        let curve = cl.loop_curve().unwrap();
        let scale = curve.iter().fold(0.0f64, |a, (_, l)| a.max(l.norm()));
        let sign = curve
            .iter()
            .max_by(|a, b| a.1.re.abs().total_cmp(&b.1.re.abs()))
            .unwrap()
            .1
            .re
            .signum();
        let worst = curve
            .iter()
            .map(|(_, l)| sign * l.re / l.norm().max(1e-300))
            .fold(f64::INFINITY, f64::min);
        eprintln!(
            "{name} {method:?}: {} points, sign of Re G {sign}, least sign * Re G / |G| {worst:.3e}, max |G| {scale:.3e}",
            curve.len()
        );
        assert!(curve.len() > 1000, "a dense grid");
        for (w, l) in &curve {
            assert!(
                sign * l.re >= -1e-9 * l.norm(),
                "{name} {method:?}: Re G = {} at {} Hz",
                l.re,
                w / (2.0 * std::f64::consts::PI)
            );
        }
        for kd in [1e-2, 1.0, 1e2, 1e4, 1e6, 1e8] {
            let v = cl.stability(sign * kd).unwrap();
            assert!(v.stable, "{name} {method:?}: KD {}: {v:?}", sign * kd);
        }
        // The Nyquist verdict agrees: no crossing of the negative real axis, no
        // encirclement (the curve closed to L = 0 beyond its last frequency).
        let mut cl = cl;
        cl.feedback = cl.feedback.scaled(sign * 1e4);
        let m = cl.margins().unwrap();
        assert!(
            m.gain_margin_db.is_none() && m.nyquist_unstable == 0,
            "{name}: {m:?}"
        );
    }
}

#[test]
fn several_collocated_loops_are_dissipative_together() {
    // Two patches, each its own extension: the loop transfer matrix KD G(j w) has a
    // Hermitian part of one sign (semidefinite) at every frequency.
    let spans = [(0.1, 0.3), (0.55, 0.8)];
    let cl = extension_loops("paper-ss", Method::Elements, Some(&spans), 1.0);
    let mut ws = cl.ghm_model.workspace();
    let mut signs = Vec::new();
    for i in 0..=1200 {
        let f = 10f64.powf(i as f64 * 5.0 / 1200.0);
        let l = cl
            .loop_matrix_at(2.0 * std::f64::consts::PI * f, &mut ws)
            .unwrap();
        let h = Mat::from_fn(2, 2, |a, b| (l[(a, b)] + l[(b, a)].conj()) * 0.5);
        let e = h.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
        let norm = l.norm_l2();
        signs.push((f, e[0] / norm, e[1] / norm));
    }
    let negative = signs.iter().all(|s| s.2 <= 1e-9);
    let positive = signs.iter().all(|s| s.1 >= -1e-9);
    assert!(negative || positive, "{:?}", &signs[..5]);
    let sign = if negative { -1.0 } else { 1.0 };
    for kd in [1.0, 1e2, 1e4, 1e6, 1e8] {
        let v = cl.stability(sign * kd).unwrap();
        assert!(v.stable, "KD {}: {v:?}", sign * kd);
    }
    // Neither locus crosses the negative real axis in the dissipative sign: no gain margin.
    let cl = extension_loops("paper-ss", Method::Elements, Some(&spans), sign * 1e4);
    let m = cl.margins_of_loci().unwrap();
    assert!(m.gain_margin_db.is_none(), "{m:?}");
    assert_eq!(m.nyquist_unstable, 0, "{m:?}");
}
