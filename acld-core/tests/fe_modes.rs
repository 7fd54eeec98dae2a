//! Natural and damped modes of the finite elements (acld_core::fe_modes) against
//! the dense eigen-decomposition and the assumed modes refined.

use acld_core::fe::FiniteElements;
use acld_core::layout::{Layout, ModeCounts};
use acld_core::{scenarios, Model};

const PAPER: [&str; 3] = ["paper-ss", "paper-clamped", "paper-cantilever"];

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn fe(name: &str, elements: usize) -> FiniteElements {
    FiniteElements::new(
        &Layout::new(scenarios::builtin(name).unwrap()).unwrap(),
        elements,
    )
    .unwrap()
}

fn am(name: &str, n: usize) -> Model {
    let mut s = scenarios::builtin(name).unwrap();
    s.modes = ModeCounts {
        flexural: n,
        longitudinal: n,
    };
    Model::new(&Layout::new(s).unwrap()).unwrap()
}

/// Inertia bisection on the banded matrices finds the same flexural modes as the
/// dense generalized eigen-decomposition (same count, same order, to 1e-9).
#[test]
fn banded_natural_frequencies_equal_dense() {
    for name in PAPER {
        let m = fe(name, 30);
        let (b, d) = (
            m.natural_frequencies(6).unwrap(),
            m.natural_frequencies_dense(6).unwrap(),
        );
        assert_eq!(b.len(), d.len(), "{name}");
        for (x, y) in b.iter().zip(&d) {
            assert!(rel(*x, *y) < 1e-9, "{name}: {x} vs {y}");
        }
    }
}

/// The damped modes of the finite elements (160 elements) and of the assumed
/// modes (24 and 48) are the same modes: the damped frequency within 2e-5 and the
/// modal loss factor within 2e-4 at 48 modes, the loss factor closer at 48 than
/// at 24 modes where above 1e-6; and the
/// modal-strain-energy estimate within 5% of the complex eigenvalue's loss factor
/// (light damping).
#[test]
fn damped_modes_agree_with_assumed_modes() {
    for name in PAPER {
        let f = fe(name, 160).damped_modes(4).unwrap();
        let a32 = am(name, 24).damped_modes(4).unwrap();
        let a64 = am(name, 48).damped_modes(4).unwrap();
        assert_eq!(f.len(), 4, "{name}");
        for (i, m) in f.iter().enumerate() {
            let (e32, e64) = (
                rel(a32[i].loss_factor, m.loss_factor),
                rel(a64[i].loss_factor, m.loss_factor),
            );
            assert!(
                rel(a64[i].freq_hz, m.freq_hz) < 2e-5,
                "{name} mode {}: {:?} vs {m:?}",
                i + 1,
                a64[i]
            );
            assert!(
                e64 < 2e-4 && (e64 < e32 || e64 < 1e-6),
                "{name} mode {}: loss factor errors 24 {e32:e} 48 {e64:e}",
                i + 1
            );
            assert!(
                rel(m.mse_loss_factor, m.loss_factor) < 0.05,
                "{name} mode {}: {m:?}",
                i + 1
            );
            assert!(m.loss_factor > 0.0);
        }
    }
}

/// The undamped modes of the finite elements converge onto those of the assumed
/// modes' own limit: 80 and 320 elements agree to 2e-6 (measured 1.1e-6),
/// and the assumed modes at 32 agree with them to 1.5e-5 (measured 9.4e-6; the
/// assumed modes converge slowly, see tests/fe_agreement.rs).
#[test]
fn natural_frequencies_converged() {
    for name in PAPER {
        let f80 = fe(name, 80).natural_frequencies(4).unwrap();
        let f320 = fe(name, 320).natural_frequencies(4).unwrap();
        let a32: Vec<f64> = am(name, 32)
            .natural_frequencies(4)
            .unwrap()
            .iter()
            .map(|m| m.freq_hz)
            .collect();
        for i in 0..4 {
            assert!(
                rel(f80[i], f320[i]) < 2e-6,
                "{name} mode {}: {} vs {}",
                i + 1,
                f80[i],
                f320[i]
            );
            assert!(
                rel(a32[i], f320[i]) < 1.5e-5,
                "{name} mode {}: {} vs {}",
                i + 1,
                a32[i],
                f320[i]
            );
        }
    }
}

fn layerwise(name: &str, order: usize, elements: usize) -> FiniteElements {
    let mut s = scenarios::builtin(name).unwrap();
    s.discretization.order = order;
    s.beam.kinematics = acld_core::layout::Kinematics::Layerwise;
    FiniteElements::new(&Layout::new(s).unwrap(), elements).unwrap()
}

/// Fine meshes: the fixed point of the layerwise cantilever's mode 3 at 320 cubic
/// elements wandered at 3.4e-10 (the eigenvalue's own round-off) and was
/// NoConvergence at the 1e-10 tolerance; it is now accepted as stalled. The
/// natural and damped modes there, and at 80 and 500 elements of order 8, agree
/// with the converged value (order 8 at 80 elements, itself checked against the
/// dense eigenproblem at 20) to the discretization error and the round-off:
/// 2e-6 (measured 4.2e-6 at order 8, 500 elements, from the assembled
/// matrices' round-off, which grows with the element count).
#[test]
fn fine_meshes_converge_onto_the_converged_value() {
    let name = "paper-cantilever";
    let coarse = layerwise(name, 8, 20);
    let (b, d) = (
        coarse.natural_frequencies(4).unwrap(),
        coarse.natural_frequencies_dense(4).unwrap(),
    );
    for (x, y) in b.iter().zip(&d) {
        assert!(rel(*x, *y) < 1e-9, "banded {x} vs dense {y}");
    }
    let reference = layerwise(name, 8, 80);
    let f_ref = reference.natural_frequencies(4).unwrap();
    let d_ref = reference.damped_modes(4).unwrap();
    for (i, (x, y)) in f_ref.iter().zip(&b).enumerate() {
        assert!(
            rel(*x, *y) < 1e-6,
            "mode {}: 80 vs 20 elements: {x} vs {y}",
            i + 1
        );
    }
    for (order, elements, tol) in [(3, 320, 2e-6), (8, 500, 1e-5)] {
        let m = layerwise(name, order, elements);
        let f = m.natural_frequencies(4).unwrap();
        for (i, (x, y)) in f.iter().zip(&f_ref).enumerate() {
            assert!(
                rel(*x, *y) < tol,
                "order {order} at {elements}: mode {}: {x} vs {y}",
                i + 1
            );
        }
        if elements <= 320 {
            let d = m.damped_modes(4).unwrap();
            for (i, (x, y)) in d.iter().zip(&d_ref).enumerate() {
                assert!(
                    rel(x.freq_hz, y.freq_hz) < tol && rel(x.loss_factor, y.loss_factor) < 1e-4,
                    "order {order} at {elements}: damped mode {}: {x:?} vs {y:?}",
                    i + 1
                );
            }
        }
    }
}

/// The element cap: at `MAX_ELEMENTS` (500) the natural and damped modes of the
/// cubic and the order-8 elements still agree with the converged value (80
/// elements of order 8) to 2e-6 in the natural frequencies, 1e-5 in the damped
/// ones and 2e-5 in the modal loss factors (measured at 500: 2.2e-7, 1.4e-6,
/// 2.8e-8 cubic; 2.2e-7, 5.8e-7, 2.2e-7 at order 8); at 2000 (the cap before) f1
/// was 8.8e-4 off and the damped modes of order 8 did not converge. One more
/// element is refused, naming the field and the range.
#[test]
fn the_element_cap_keeps_the_modes_converged() {
    use acld_core::fe::MAX_ELEMENTS;
    let name = "paper-cantilever";
    let at = |order: usize, elements: usize| {
        let mut s = scenarios::builtin(name).unwrap();
        s.discretization.order = order;
        FiniteElements::new(&Layout::new(s).unwrap(), elements)
    };
    let reference = at(8, 80).unwrap();
    let (f_ref, d_ref) = (
        reference.natural_frequencies(4).unwrap(),
        reference.damped_modes(4).unwrap(),
    );
    for order in [3, 8] {
        let m = at(order, MAX_ELEMENTS).unwrap();
        for (i, (x, y)) in m
            .natural_frequencies(4)
            .unwrap()
            .iter()
            .zip(&f_ref)
            .enumerate()
        {
            assert!(
                rel(*x, *y) < 2e-6,
                "order {order} at {MAX_ELEMENTS}: mode {}: {x} vs {y}",
                i + 1
            );
        }
        for (i, (x, y)) in m.damped_modes(4).unwrap().iter().zip(&d_ref).enumerate() {
            assert!(
                rel(x.freq_hz, y.freq_hz) < 1e-5 && rel(x.loss_factor, y.loss_factor) < 2e-5,
                "order {order} at {MAX_ELEMENTS}: damped mode {}: {x:?} vs {y:?}",
                i + 1
            );
        }
        let err = at(order, MAX_ELEMENTS + 1).unwrap_err().to_string();
        assert!(
            err.contains("discretization.elements")
                && err.contains(&format!("1 to {MAX_ELEMENTS}")),
            "{err}"
        );
    }
}
