//! The rational fit against known rational functions sampled without noise.

use acld_control::fit::{fit, FitMethod, PoleResidue};
use num_complex::Complex64 as c64;

/// A known stable, biproper H of order 5: one real pole, two lightly damped pairs.
fn known() -> PoleResidue {
    PoleResidue {
        poles: vec![
            c64::new(-300.0, 0.0),
            c64::new(-20.0, 2.0 * std::f64::consts::PI * 60.0),
            c64::new(-150.0, 2.0 * std::f64::consts::PI * 400.0),
        ],
        residues: vec![
            c64::new(5.0e4, 0.0),
            c64::new(1.0e3, -4.0e3),
            c64::new(-2.0e4, 7.0e3),
        ],
        direct: 3.0,
    }
}

fn samples(h: &PoleResidue, n: usize) -> Vec<(f64, c64)> {
    (0..n)
        .map(|i| {
            let f = 10.0 * (1000.0f64 / 10.0).powf(i as f64 / (n - 1) as f64);
            let w = 2.0 * std::f64::consts::PI * f;
            (w, h.at(c64::new(0.0, w)))
        })
        .collect()
}

#[test]
fn vector_fitting_reproduces_a_known_rational_function() {
    let h = known();
    let data = samples(&h, 300);
    let f = fit(&data, 5, FitMethod::VectorFitting).unwrap();
    assert!(f.rms_relative_error < 1e-9, "{f:?}");
    // The poles themselves, not only the values on the axis.
    let mut got = f.model.poles.clone();
    got.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    let mut want = h.poles.clone();
    want.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).norm() < 1e-6 * w.norm(), "{g} against {w}");
    }
    // Off the axis too (a point in the right half-plane).
    let s = c64::new(500.0, 900.0);
    assert!((f.model.at(s) / h.at(s) - 1.0).norm() < 1e-7);
    // Zeros, poles and gain give the same function.
    let zpk = f.model.to_zpk(f.omega0).unwrap();
    assert!(zpk.is_stable_proper());
    assert_eq!(zpk.poles.len(), 5);
    assert_eq!(zpk.zeros.len(), 5);
    assert!((zpk.gain - 3.0).abs() < 1e-8);
    for &(w, hv) in data.iter().step_by(17) {
        let z = zpk.at(c64::new(0.0, w));
        assert!((z / hv - 1.0).norm() < 1e-7, "zpk {z} against {hv}");
    }
}

#[test]
fn a_strictly_proper_function_gets_fewer_zeros_than_poles() {
    let mut h = known();
    h.direct = 0.0;
    let data = samples(&h, 200);
    let f = fit(&data, 5, FitMethod::VectorFitting).unwrap();
    assert!(f.rms_relative_error < 1e-8, "{f:?}");
    let zpk = f.model.to_zpk(f.omega0).unwrap();
    assert!(zpk.zeros.len() < 5, "{:?}", zpk.zeros);
    for &(w, hv) in data.iter().step_by(13) {
        assert!((zpk.at(c64::new(0.0, w)) / hv - 1.0).norm() < 1e-6);
    }
}

#[test]
fn fixed_poles_cannot_find_poles_they_do_not_start_from() {
    // With the starting poles the fixed-pole fit cannot find the known ones.
    let h = known();
    let data = samples(&h, 200);
    let fixed = fit(&data, 5, FitMethod::FixedPoles).unwrap();
    let vf = fit(&data, 5, FitMethod::VectorFitting).unwrap();
    assert!(fixed.rms_relative_error > 100.0 * vf.rms_relative_error);
    assert_eq!(fixed.iterations, 0);
}

#[test]
fn bad_orders_and_samples_are_refused() {
    let data = samples(&known(), 10);
    assert!(fit(&data, 0, FitMethod::VectorFitting).is_err());
    assert!(fit(&data, 41, FitMethod::VectorFitting).is_err());
    assert!(fit(&data[..3], 5, FitMethod::VectorFitting).is_err());
    let mut bad = data.clone();
    bad[2].1 = c64::new(f64::NAN, 0.0);
    assert!(fit(&bad, 3, FitMethod::VectorFitting).is_err());
}

/// The Nyquist verdict on the plant's grid against the poles of the closed loop with
/// the controller's own states, across a gain sweep through the stability boundary.
#[test]
fn nyquist_verdict_of_a_rational_controller_equals_its_poles() {
    use acld_control::analysis::ClosedLoop;
    use acld_control::fit::closed_loop_eigenvalues;
    use acld_control::tuning::LoopPlant;
    use acld_control::{Feedback, HostDamping, Sensor};
    let mut s = acld_core::scenarios::builtin("paper-cantilever").unwrap();
    // On the assumed modes (closed forms and modal checks; the default is the elements).
    s.discretization.method = acld_core::layout::Method::Modes;
    s.modes.flexural = 6;
    s.modes.longitudinal = 6;
    let layout = acld_core::Layout::new(s).unwrap();
    let sensor = Sensor::Point { xi: 1.0 };
    let cl = ClosedLoop::new(
        &layout,
        Feedback::common(1, sensor, 0.0, 0.0),
        HostDamping::Reject,
    )
    .unwrap();
    // A lead-lag with a lightly damped pair: H = g (s + 200)(s^2 + ...) / ...
    let base = PoleResidue {
        poles: vec![c64::new(-2000.0, 0.0), c64::new(-60.0, 900.0)],
        residues: vec![c64::new(4.0e8, 0.0), c64::new(-3.0e7, 5.0e7)],
        direct: 2.0e5,
    };
    let mut extra = Vec::new();
    for t in -20..=20 {
        extra.push(900.0 + 60.0 * t as f64 * 0.5);
    }
    let plant = LoopPlant::new(&layout, sensor, &extra).unwrap();
    let mut verdicts = Vec::new();
    for g in [-8.0, -4.0, -2.0, -1.0, -0.5, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0] {
        let h = PoleResidue {
            poles: base.poles.clone(),
            residues: base.residues.iter().map(|r| r * g).collect(),
            direct: base.direct * g,
        };
        let poles_unstable = closed_loop_eigenvalues(&cl, std::slice::from_ref(&h))
            .unwrap()
            .iter()
            .filter(|l| l.re > 0.0)
            .count() as i64;
        let m = plant.margins(&|_, s| h.at(s));
        assert_eq!(m.unstable, poles_unstable, "gain {g}");
        verdicts.push(poles_unstable == 0);
    }
    // The sweep crosses the boundary (both verdicts occur).
    assert!(
        verdicts.iter().any(|&v| v) && verdicts.iter().any(|&v| !v),
        "{verdicts:?}"
    );
}
