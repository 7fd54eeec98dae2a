//! The closed-loop poles as a low-rank update of the open loop's eigenbasis against the
//! dense Hessenberg/QR of the closed-loop matrix: every pole, matched one to one, and
//! the stability verdict, over laws (displacement, rate, low-pass, rational, two patches
//! with their own sensors), gains through the stability boundary and both
//! discretizations.

use acld_control::{ClosedLoop, Feedback, HostDamping, Rational, Sensor, Stability};
use acld_core::layout::Method;
use acld_core::{scenarios, Layout};
use num_complex::Complex64 as c64;

fn layout(name: &str, modes: bool, patches: Option<&[(f64, f64)]>) -> Layout {
    let mut s = scenarios::builtin(name).unwrap();
    if let Some(p) = patches {
        s = s.with_patch_extents(p).unwrap();
    }
    if modes {
        s.discretization.method = Method::Modes;
        s.modes.flexural = 12;
        s.modes.longitudinal = 12;
    }
    Layout::new(s).unwrap()
}

/// The largest distance of a one-to-one matching of `a` to `b` (each of `a`, largest
/// first, to the nearest unmatched of `b`), relative to `|b| + 1e-12 max |b|`.
fn matched(a: &[c64], b: &[c64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let top = b.iter().fold(0.0f64, |m, l| m.max(l.norm()));
    let mut order: Vec<c64> = a.to_vec();
    order.sort_by(|x, y| y.norm().total_cmp(&x.norm()));
    let mut used = vec![false; b.len()];
    let mut worst = 0.0f64;
    for x in order {
        let (j, d) = b
            .iter()
            .enumerate()
            .filter(|(j, _)| !used[*j])
            .map(|(j, y)| (j, (x - y).norm()))
            .min_by(|p, q| p.1.total_cmp(&q.1))
            .unwrap();
        used[j] = true;
        worst = worst.max(d / (b[j].norm() + 1e-12 * top));
    }
    worst
}

fn check(name: &str, cl: &ClosedLoop, gains: &[f64]) {
    for &g in gains {
        assert!(
            cl.eigenvalues_structured(g),
            "{name} x{g}: the eigenbasis update fell back to the dense QR"
        );
        let fast = cl.eigenvalues(g).unwrap();
        let dense = cl.eigenvalues_dense(g).unwrap();
        let d = matched(&fast, &dense);
        eprintln!("{name} x{g}: {} poles, worst {d:.2e}", fast.len());
        assert!(d <= 1e-9, "{name} x{g}: a pole {d:e} from the dense QR's");
        let (a, b) = (Stability::of(fast), Stability::of(dense));
        assert_eq!(a.stable, b.stable, "{name} x{g}: the verdicts differ");
        assert_eq!(a.unstable, b.unstable, "{name} x{g}");
        let scale = b.rounding / acld_control::analysis::ROUNDING_SHARE;
        assert!(
            (a.max_real_part - b.max_real_part).abs() <= 1e-12 * scale,
            "{name} x{g}: largest real part {:e} against {:e}",
            a.max_real_part,
            b.max_real_part
        );
    }
}

#[test]
fn the_eigenbasis_update_gives_the_dense_poles_on_the_default_elements() {
    let cant = layout("paper-cantilever", false, None);
    // Displacement feedback from the tip: stable from -2.92e5 to +2.16e6 (issue 16).
    let cl = ClosedLoop::new(
        &cant,
        Feedback::common(1, Sensor::Point { xi: 1.0 }, 3e5, 0.0),
        HostDamping::Reject,
    )
    .unwrap();
    check("cantilever KP", &cl, &[0.0, 0.3, 1.0, 6.0, 8.0, -0.9, -1.1]);
    // Rate feedback from a point (unstable at any gain: spillover), with a low-pass.
    let mut fb = Feedback::common(1, Sensor::Point { xi: 1.0 }, 0.0, 40.0);
    check(
        "cantilever KD",
        &ClosedLoop::new(&cant, fb.clone(), HostDamping::Reject).unwrap(),
        &[0.5, 1.0, -1.0, 30.0],
    );
    fb.cutoff_hz = Some(1000.0);
    fb.loops[0].kp = 1e5;
    check(
        "cantilever PD, 1 kHz low-pass",
        &ClosedLoop::new(&cant, fb, HostDamping::Reject).unwrap(),
        &[1.0, 3.0],
    );
    // Collocated rate feedback on the extension (dissipative).
    check(
        "cantilever extension KD",
        &ClosedLoop::new(
            &cant,
            Feedback::common(1, Sensor::Extension { patch: 0 }, 0.0, -1e6),
            HostDamping::Reject,
        )
        .unwrap(),
        &[1.0, 10.0],
    );
}

#[test]
fn the_eigenbasis_update_gives_the_dense_poles_for_rational_and_multi_patch_laws() {
    // A rational controller (its own two states) on the simply supported beam.
    let ss = layout("paper-ss", false, None);
    let mut fb = Feedback::common(1, Sensor::Point { xi: 0.5 }, 0.0, 0.0);
    fb.loops[0].rational = Some(Rational {
        gain: -1e9,
        zeros: vec![c64::new(-100.0, 0.0)],
        poles: vec![
            c64::new(-2000.0, 0.0),
            c64::new(-3000.0, 1000.0),
            c64::new(-3000.0, -1000.0),
        ],
    });
    // A rational loop stays on the dense QR (the update missed a fitted order-4
    // controller's poles by 1e-5 in tests/ideal_control.rs): what it gives is the dense.
    let cl = ClosedLoop::new(&ss, fb, HostDamping::Reject).unwrap();
    for g in [0.1, 1.0] {
        assert!(
            !cl.eigenvalues_structured(g),
            "ss rational x{g}: not the dense QR"
        );
        assert_eq!(cl.eigenvalues(g).unwrap(), cl.eigenvalues_dense(g).unwrap());
    }
    // Two patches, each its own sensor and gains (a rank-2 update), with a low-pass.
    let two = layout("paper-ss", false, Some(&[(0.05, 0.25), (0.55, 0.8)]));
    let mut fb = Feedback::common(2, Sensor::Point { xi: 0.3 }, -1e6, 0.0);
    fb.loops[1].sensor = Sensor::SlopeDifference { patch: 1 };
    fb.loops[1].kp = 3e3;
    fb.loops[1].kd = 0.5;
    check(
        "ss two patches",
        &ClosedLoop::new(&two, fb.clone(), HostDamping::Reject).unwrap(),
        &[0.5, 1.0, 4.0],
    );
    fb.cutoff_hz = Some(5000.0);
    check(
        "ss two patches, low-pass",
        &ClosedLoop::new(&two, fb, HostDamping::Reject).unwrap(),
        &[1.0],
    );
    // The assumed modes 12/12 (the paper's model).
    let modes = layout("paper-cantilever", true, None);
    check(
        "cantilever modes KP",
        &ClosedLoop::new(
            &modes,
            Feedback::common(1, Sensor::Point { xi: 1.0 }, 3e5, 0.0),
            HostDamping::Reject,
        )
        .unwrap(),
        &[1.0, 5.0],
    );
}

/// The classified poles (kinds from the eigenvectors' energy shares) from the
/// eigenbasis update against those from the dense QR's eigenvectors: the same kind for
/// every pole (matched by value) and the flexural share to 1e-6, and so the same
/// closed-loop modes.
#[test]
fn the_eigenbasis_update_classifies_the_poles_as_the_dense_qr() {
    let cant = layout("paper-cantilever", false, None);
    let mut pd = Feedback::common(1, Sensor::Point { xi: 1.0 }, 1e5, 40.0);
    pd.cutoff_hz = Some(1000.0);
    let two = layout("paper-ss", false, Some(&[(0.05, 0.25), (0.55, 0.8)]));
    let mut fb2 = Feedback::common(2, Sensor::Point { xi: 0.3 }, -1e6, 0.0);
    fb2.loops[1].sensor = Sensor::SlopeDifference { patch: 1 };
    fb2.loops[1].kd = 0.5;
    for (name, cl, g) in [
        (
            "cantilever KP",
            ClosedLoop::new(
                &cant,
                Feedback::common(1, Sensor::Point { xi: 1.0 }, 3e5, 0.0),
                HostDamping::Reject,
            )
            .unwrap(),
            1.0,
        ),
        (
            "cantilever PD, low-pass",
            ClosedLoop::new(&cant, pd, HostDamping::Reject).unwrap(),
            1.0,
        ),
        (
            "ss two patches",
            ClosedLoop::new(&two, fb2, HostDamping::Reject).unwrap(),
            1.0,
        ),
    ] {
        let fast = cl.poles(g).unwrap();
        let dense = cl.poles_dense(g).unwrap();
        assert_eq!(fast.len(), dense.len());
        let mut used = vec![false; dense.len()];
        let mut worst = 0.0f64;
        for p in &fast {
            let z = c64::new(p.re, p.im);
            let (j, _) = dense
                .iter()
                .enumerate()
                .filter(|(j, _)| !used[*j])
                .map(|(j, q)| (j, (c64::new(q.re, q.im) - z).norm()))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            used[j] = true;
            assert_eq!(
                p.kind, dense[j].kind,
                "{name}: pole {z} is {:?} by the dense QR",
                dense[j].kind
            );
            worst = worst.max((p.flexural_share - dense[j].flexural_share).abs());
        }
        eprintln!("{name}: flexural shares within {worst:.1e}");
        assert!(worst <= 1e-6, "{name}: flexural share {worst:e} off");
        let modes = cl.modes(g).unwrap();
        let reference: Vec<f64> = dense
            .iter()
            .filter(|p| p.kind == acld_control::PoleKind::Flexural)
            .map(|p| p.freq_hz())
            .collect();
        assert_eq!(modes.len(), reference.len(), "{name}");
        for (m, f) in modes.iter().zip(&reference) {
            assert!(
                (m.freq_hz - f).abs() <= 1e-9 * f,
                "{name}: {} Hz against {f}",
                m.freq_hz
            );
        }
    }
}
