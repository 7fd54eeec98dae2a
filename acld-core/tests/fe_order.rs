//! The higher element orders (`[discretization] order`, `acld_core::fe`): w of
//! degree p with C1 bubbles, the axial fields of degree p - 1. Each order
//! converges at its own rate, agrees with the cubic elements and the assumed
//! modes refined, keeps the energy balance, and its closed-form far-field
//! transform and natural frequencies agree with independent computations.

use acld_core::fe::{FiniteElements, MAX_ORDER};
use acld_core::layout::Kinematics;
use acld_core::{c64, AcldError, Layout};
use acld_testkit::fe::{
    balance_loads, balance_voltage, elements, modes, power_balance, rel, scenario, with_modes,
    with_order, Measures, Power, PAPER,
};
use std::f64::consts::PI;

fn fe(name: &str, count: usize, order: usize) -> FiniteElements {
    elements(with_order(scenario(name), order), count)
}

fn measures(m: &FiniteElements, f: f64) -> Measures {
    Measures::elements(m, f, Power::Without)
}

/// Relative errors of the passive and max loss factors, the complex voltage and the KE.
fn errors(m: &FiniteElements, r: &FiniteElements, f: f64) -> [f64; 4] {
    measures(m, f).relative_errors(&measures(r, f))
}

/// Energies converge as h^(2(p-1)) for w of degree p (its curvature and the axial
/// strain of degree p - 2 in the error): the observed order from 10 to 20 to 40
/// elements, against order 8 at 40 elements, within 1 below and 1.5 above
/// 2(p-1) for orders 4 and 5 at 3 kHz (where the error is far above round-off;
/// observed 5.6-6.9 for order 4 and 7.2-8.1 for order 5).
#[test]
#[allow(clippy::needless_range_loop)]
fn higher_orders_converge_at_their_rate() {
    for name in ["paper-ss", "paper-cantilever"] {
        let r = fe(name, 40, 8);
        for p in [4, 5] {
            let expected = 2.0 * (p as f64 - 1.0);
            let e: Vec<[f64; 4]> = [10, 20, 40]
                .iter()
                .map(|&n| errors(&fe(name, n, p), &r, 3000.0))
                .collect();
            for q in 0..2 {
                let orders = [(e[0][q] / e[1][q]).log2(), (e[1][q] / e[2][q]).log2()];
                assert!(
                    e[2][q] > 1e-11,
                    "{name} order {p} quantity {q}: error at the floor"
                );
                for o in orders {
                    assert!(
                        (expected - 1.0..=expected + 1.5).contains(&o),
                        "{name} order {p} quantity {q}: orders {orders:?}, errors {:?}",
                        [e[0][q], e[1][q], e[2][q]]
                    );
                }
            }
        }
    }
}

/// Every order above 3 on a coarse mesh agrees with the cubic elements refined
/// (160 elements, a different basis; finer cubic meshes gain nothing at these
/// frequencies: their round-off, growing as h^-4, reaches 1e-6 at 320) to 1e-6
/// in both loss factors, the complex voltage and the KE, and with
/// the assumed modes at 128 modes (an independent discretization) within their
/// own convergence (tests/fe_agreement.rs limits).
#[test]
fn higher_orders_agree_with_refined_cubic_and_assumed_modes() {
    let am_limits = [1.5e-5, 6e-5, 1e-5, 6e-5];
    for name in PAPER {
        let cubic = fe(name, 160, 3);
        let am = modes(with_modes(scenario(name), 128, 128));
        for (n, p) in [(10, 8), (10, 7), (20, 6)] {
            let m = fe(name, n, p);
            for f in [60.0, 250.0, 640.0] {
                let e = errors(&m, &cubic, f);
                assert!(
                    e.iter().all(|x| *x < 1e-6),
                    "{name} {n}:{p} {f} Hz vs 160 cubic: {e:?}"
                );
                let x = measures(&m, f);
                let ea = Measures::modes(&am, f, Power::Without).relative_errors(&x);
                for (k, (e, lim)) in ea.iter().zip(am_limits).enumerate() {
                    assert!(
                        *e < lim,
                        "{name} {n}:{p} {f} Hz vs 128 modes, quantity {k}: {e:e}"
                    );
                }
            }
        }
    }
}

/// Input power (pressure, a point force, the piezo at any voltage) equals the
/// power dissipated in the viscoelastic layer and the host, to 1e-9, at every
/// order, under both kinematics.
#[test]
fn energy_balance_at_every_order() {
    for name in PAPER {
        for layerwise in [false, true] {
            for p in [4, 6, MAX_ORDER] {
                let mut s = balance_loads(with_order(scenario(name), p));
                if layerwise {
                    s.beam.kinematics = Kinematics::Layerwise;
                }
                let m = elements(s, 8);
                let mut ws = m.workspace();
                for (i, f) in [3.0, 420.0, 5000.0].into_iter().enumerate() {
                    let (pin, pd) = power_balance(&m, &mut ws, f, &balance_voltage(i));
                    assert!(
                        pd > 0.0 && rel(pin, pd) < 1e-9,
                        "{name} order {p} layerwise {layerwise} {f} Hz: in {pin} out {pd}"
                    );
                }
            }
        }
    }
}

/// The closed-form far-field transform (moments of the bubbles' monomials) equals
/// the Gauss sums of `w` per element, for wavenumbers from 0.1 to 300 per beam length.
#[test]
fn transform_pair_matches_gauss_sums_at_every_order() {
    for p in [4, 6, MAX_ORDER] {
        let m = fe("paper-cantilever", 6, p);
        let mut ws = m.workspace();
        let w = 2.0 * PI * 700.0;
        m.respond(w, &mut ws).unwrap();
        let q = m.amplitudes(&ws, &[c64::new(3.0, -1.0)]);
        let scale = m.transform(&q, 0.0).norm();
        for kappa in [0.1, 1.7, 5.0, 11.0, 40.0, 300.0] {
            let (plus, minus) = m.transform_pair(&q, kappa);
            let (gp, gm) = (m.transform(&q, kappa), m.transform(&q, -kappa));
            let e = (plus - gp).norm().max((minus - gm).norm()) / scale;
            assert!(e < 1e-11, "order {p} kappa {kappa}: {e:e}");
        }
    }
}

/// The natural frequencies (inertia bisection on the skyline, the bubbles counted
/// as flexural dofs) of order 7 at 10 elements equal those of 80 cubic elements
/// to 3e-7 (the first three, on every paper beam; the cubic's own error, 1.3e-7
/// at mode 3, grows as beta^4) and of order 8 at 20 elements to 1e-9.
#[test]
fn higher_order_natural_frequencies_match_refined_cubic() {
    for name in PAPER {
        let a = fe(name, 10, 7).natural_frequencies(3).unwrap();
        let b = fe(name, 80, 3).natural_frequencies(3).unwrap();
        let c = fe(name, 20, 8).natural_frequencies(3).unwrap();
        for (i, ((x, y), z)) in a.iter().zip(&b).zip(&c).enumerate() {
            assert!(rel(*x, *y) < 3e-7, "{name} mode {}: {x} vs {y}", i + 1);
            assert!(rel(*x, *z) < 1e-9, "{name} mode {}: {x} vs {z}", i + 1);
        }
    }
}

/// An order outside 3..=MAX_ORDER is refused, naming `discretization.order`.
#[test]
fn order_out_of_range_is_refused() {
    for p in [0, 2, MAX_ORDER + 1] {
        match Layout::new(with_order(scenario("paper-ss"), p)) {
            Err(AcldError::InvalidInput { field, .. }) => {
                assert_eq!(field, "discretization.order")
            }
            other => panic!("order {p}: {other:?}"),
        }
    }
}
