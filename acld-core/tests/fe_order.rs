//! The higher element orders (`[discretization] order`, `acld_core::fe`): w of
//! degree p with C1 bubbles, the axial fields of degree p - 1. Each order
//! converges at its own rate, agrees with the cubic elements and the assumed
//! modes refined, keeps the energy balance, and its closed-form far-field
//! transform and natural frequencies agree with independent computations.

use acld_core::fe::{FiniteElements, MAX_ORDER};
use acld_core::layout::{ModeCounts, PointForce};
use acld_core::{c64, scenarios, AcldError, ControlProblem, Layout, Model};
use std::f64::consts::PI;

const PAPER: [&str; 3] = ["paper-ss", "paper-clamped", "paper-cantilever"];

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

fn layout(name: &str, order: usize) -> Layout {
    let mut s = scenarios::builtin(name).unwrap();
    s.discretization.order = order;
    Layout::new(s).unwrap()
}

fn fe(name: &str, elements: usize, order: usize) -> FiniteElements {
    FiniteElements::new(&layout(name, order), elements).unwrap()
}

/// The largest critical loss factor of a one-patch pencil and its voltage (the
/// 2 x 2 generalized eigenproblem in closed form, MODEL.md section 5).
fn max_loss(p: &ControlProblem) -> (f64, c64) {
    let (a, b) = (&p.dissipation, &p.reference);
    let (a00, a11, a01) = (a[(0, 0)].re, a[(1, 1)].re, a[(0, 1)]);
    let (b00, b11, b01) = (b[(0, 0)].re, b[(1, 1)].re, b[(0, 1)]);
    let c2 = b00 * b11 - b01.norm_sqr();
    let c1 = -(a00 * b11 + a11 * b00) + 2.0 * (a01.conj() * b01).re;
    let c0 = a00 * a11 - a01.norm_sqr();
    let l = (-c1 + (c1 * c1 - 4.0 * c2 * c0).max(0.0).sqrt()) / (2.0 * c2);
    (l / (2.0 * PI), -(a01 - b01 * l) / (a00 - b00 * l))
}

/// Passive loss factor, max loss factor, the voltage there, passive host KE (J).
fn measures(m: &FiniteElements, f: f64) -> (f64, f64, c64, f64) {
    let w = 2.0 * PI * f;
    let mut ws = m.workspace();
    m.respond(w, &mut ws).unwrap();
    let p = m.pencil(w, &mut ws);
    let (max, v) = max_loss(&p);
    let q = m.amplitudes(&ws, &[c64::new(0.0, 0.0)]);
    (
        p.loss_factor(&[c64::new(0.0, 0.0)]),
        max,
        v,
        m.kinetic_energy(w, &q),
    )
}

/// Relative errors of the passive and max loss factors, the complex voltage and the KE.
fn errors(m: &FiniteElements, r: &FiniteElements, f: f64) -> [f64; 4] {
    let (a, b) = (measures(m, f), measures(r, f));
    [
        rel(a.0, b.0),
        rel(a.1, b.1),
        (a.2 - b.2).norm() / b.2.norm(),
        rel(a.3, b.3),
    ]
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
        let mut s = scenarios::builtin(name).unwrap();
        s.modes = ModeCounts {
            flexural: 128,
            longitudinal: 128,
        };
        let am = Model::new(&Layout::new(s).unwrap()).unwrap();
        for (n, p) in [(10, 8), (10, 7), (20, 6)] {
            let m = fe(name, n, p);
            for f in [60.0, 250.0, 640.0] {
                let e = errors(&m, &cubic, f);
                assert!(
                    e.iter().all(|x| *x < 1e-6),
                    "{name} {n}:{p} {f} Hz vs 160 cubic: {e:?}"
                );
                let w = 2.0 * PI * f;
                let pa = am.control_problem(w).unwrap();
                let (max, v) = max_loss(&pa);
                let q = am.response(w).unwrap().amplitudes(&[c64::new(0.0, 0.0)]);
                let x = measures(&m, f);
                let ea = [
                    rel(pa.loss_factor(&[c64::new(0.0, 0.0)]), x.0),
                    rel(max, x.1),
                    (v - x.2).norm() / x.2.norm(),
                    rel(am.kinetic_energy(w, &q), x.3),
                ];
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
                let mut s = scenarios::builtin(name).unwrap();
                s.beam.loss_factor = 0.02;
                if layerwise {
                    s.beam.kinematics = acld_core::layout::Kinematics::Layerwise;
                }
                s.discretization.order = p;
                s.excitation.point_forces.push(PointForce {
                    at: 0.83,
                    force: 0.01,
                    phase_deg: 30.0,
                });
                let m = FiniteElements::new(&Layout::new(s).unwrap(), 8).unwrap();
                let mut ws = m.workspace();
                for (i, f) in [3.0, 420.0, 5000.0].into_iter().enumerate() {
                    let w = 2.0 * PI * f;
                    m.respond(w, &mut ws).unwrap();
                    let v = [c64::from_polar(0.5 + i as f64, 0.7 * i as f64)];
                    let q = m.amplitudes(&ws, &v);
                    let pin = m.input_power(w, &v, &q);
                    let pd = m.dissipated_power(w, &ws, &q);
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
        let mut s = scenarios::builtin("paper-ss").unwrap();
        s.discretization.order = p;
        match Layout::new(s) {
            Err(AcldError::InvalidInput { field, .. }) => {
                assert_eq!(field, "discretization.order")
            }
            other => panic!("order {p}: {other:?}"),
        }
    }
}
