//! The shipped differences ([`sensitivities`]) against exact derivatives by the
//! complex step ([`acld_sensitivity::exact`]: the matrices and moduli stepped at
//! `p (1 + i 1e-20)`, the chain rule through the response, the envelope theorem at
//! the maximum), to 1e-6 relative to `max(1, |S|)`, for every input and quantity, on
//! the assumed modes (`method = "modes"`; the difference scheme is the same for the
//! finite elements).
//!
//! Not compared, and why:
//! - the sound power against `beam.length` and `beam.width`: the radiator
//!   (`acld_core::acoustics`) is built for real dimensions only, so the complex step
//!   does not reach its geometry;
//! - `beam.loss_factor` on the paper beams: its nominal value is 0, where the shipped
//!   code reports no relative sensitivity (the check covers it at `eta_b = 0.01`);
//! - tabulated or user-defined moduli, the layerwise kinematics and the finite
//!   elements: the exact copy of the assembly is the paper's assumed modes with the
//!   moduli written as real formulas (none of the paper beams uses them).

use acld_core::layout::{Method, PointForce};
use acld_core::scenarios::builtin;
use acld_core::viscoelastic::{ConstantModulus, Ghm, GhmTerm, ModulusModel, PaperEq24};
use acld_core::Scenario;
use acld_sensitivity::exact::exact_sensitivities;
use acld_sensitivity::{default_quantities, evaluate, sensitivities, At, Options, Quantity};

fn modes(name: &str) -> Scenario {
    let mut s = builtin(name).unwrap();
    s.discretization.method = Method::Modes;
    s
}

fn ats() -> [At; 3] {
    [
        At::Freq { freq_hz: 100.0 },
        At::Freq { freq_hz: 700.0 },
        At::Band {
            from_hz: 50.0,
            to_hz: 400.0,
            points: 5,
        },
    ]
}

/// Compares every pair; returns the number compared.
fn compare(name: &str, s: &Scenario, at: &At) -> usize {
    let qs = default_quantities(s);
    let (nominal, rows) = exact_sensitivities(s, at, &qs).unwrap();
    let shipped_nominal = evaluate(s, at, &qs).unwrap();
    for (q, (a, b)) in qs.iter().zip(nominal.iter().zip(&shipped_nominal)) {
        assert!(
            (a - b).abs() < 1e-12 * b.abs(),
            "{name} {}: {a} vs {b}",
            q.key()
        );
    }
    let st = sensitivities(s, at, &qs, &Options::default()).unwrap();
    let mut compared = 0;
    for (r, e) in st.inputs.iter().zip(&rows) {
        assert_eq!(r.key, e.key);
        for (i, q) in qs.iter().enumerate() {
            let what = format!("{name} {at:?} {} / {}", r.key, q.key());
            match (r.effects[i].elasticity, e.elasticities[i]) {
                (Some(x), Some(y)) => {
                    assert!(
                        (x - y).abs() <= 1e-6 * 1f64.max(x.abs()),
                        "{what}: shipped {x} complex step {y}"
                    );
                    compared += 1;
                }
                (None, Some(_)) => assert!(
                    r.nominal == 0.0 && r.notes.iter().any(|n| n.contains("nominal value 0")),
                    "{what}: no shipped sensitivity ({:?})",
                    r.notes
                ),
                (Some(_), None) => assert!(
                    *q == Quantity::PassiveSoundPower
                        && (r.key == "beam.length" || r.key == "beam.width"),
                    "{what}: not reached by the complex step"
                ),
                (None, None) => panic!("{what}: neither"),
            }
        }
    }
    compared
}

#[test]
fn shipped_differences_agree_with_complex_steps_on_the_paper_beams() {
    for name in [
        "paper-ss",
        "paper-clamped",
        "paper-cantilever",
        "validation",
    ] {
        let s = modes(name);
        for at in ats() {
            let n = compare(name, &s, &at);
            // Every input but eta_b (nominal 0) against every quantity, but the
            // power's two dimensions.
            let inputs = acld_sensitivity::inputs(&s).len();
            assert_eq!(n, (inputs - 1) * default_quantities(&s).len() - 2, "{name}");
        }
    }
}

fn variants() -> Vec<(&'static str, Scenario)> {
    let base = modes("paper-ss");
    let mut v = Vec::new();
    let mut s = base.clone();
    s.beam.loss_factor = 0.01;
    s.excitation.point_forces.push(PointForce {
        at: 0.37,
        force: 0.5,
        phase_deg: 30.0,
    });
    v.push(("eta_b and a point force", s));
    let mut s = base.clone();
    s.patches[0].viscoelastic.modulus =
        ModulusModel::Constant(ConstantModulus::new(8e5, 0.8).unwrap());
    v.push(("constant modulus", s));
    let mut s = base.clone();
    s.patches[0].viscoelastic.modulus = ModulusModel::Fractional(
        acld_core::fractional::Fractional::new(3e5, 3e7, 0.5, 1e-5).unwrap(),
    );
    v.push(("fractional modulus", s));
    let mut s = base.clone();
    let mut g = Ghm::from_eq24(&PaperEq24::ISD112);
    g.terms.push(GhmTerm {
        alpha: 2.0,
        zeta: 1.5,
        omega_hat: 3e3,
    });
    s.patches[0].viscoelastic.modulus = ModulusModel::Ghm(g);
    v.push(("two-term GHM", s));
    let s = base
        .with_patch_extents(&[(0.1, 0.35), (0.55, 0.8)])
        .unwrap();
    v.push(("two patches", s));
    v
}

/// The other moduli, `eta_b`, a point force (amplitude and position), two patches.
#[test]
fn shipped_differences_agree_with_complex_steps_beyond_the_paper() {
    for (name, s) in variants() {
        for at in ats() {
            assert!(compare(name, &s, &at) > 100, "{name}");
        }
    }
}

/// The check can fail: near 312.5 Hz on paper-ss with `eta_b` and a point force, the
/// plain fourth-order difference at the default step misses `d ln |V| / dx` of the
/// patch start by far more than 1e-6 (the shipped code refines the step there).
#[test]
fn a_fixed_step_difference_fails_the_check_where_the_shipped_one_refines() {
    let (_, s) = variants().remove(0);
    let at = At::Freq { freq_hz: 312.5 };
    let q = [Quantity::MaxVoltage(1)];
    let (_, rows) = exact_sensitivities(&s, &at, &q).unwrap();
    let exact = rows
        .iter()
        .find(|r| r.key == "patch[1].start")
        .unwrap()
        .elasticities[0]
        .unwrap();
    let l = |t: f64| {
        let mut u = s.clone();
        u.patches[0].start += t;
        evaluate(&u, &at, &q).unwrap()[0].ln()
    };
    let h = acld_sensitivity::DEFAULT_STEP;
    let fixed =
        (-l(2.0 * h) + 8.0 * l(h) - 8.0 * l(-h) + l(-2.0 * h)) / (12.0 * h) / (s.beam.length * 1e3);
    assert!(
        (fixed - exact).abs() > 1e-2 * exact.abs(),
        "{fixed} vs {exact}"
    );
    let st = sensitivities(&s, &at, &q, &Options::default()).unwrap();
    let shipped = st
        .inputs
        .iter()
        .find(|i| i.key == "patch[1].start")
        .unwrap()
        .effects[0]
        .elasticity
        .unwrap();
    assert!(
        (shipped - exact).abs() < 1e-6 * exact.abs(),
        "{shipped} vs {exact}"
    );
}

/// The exact derivatives against closed forms: a bare beam's frequencies scale as
/// `h_b sqrt(E_b / rho_b) / a^2`, its kinetic energy as `p^2`, and a treated beam's
/// loss factors do not depend on the load.
#[test]
fn complex_steps_match_the_closed_forms() {
    let qs = [
        Quantity::NaturalFrequency(1),
        Quantity::NaturalFrequency(2),
        Quantity::NaturalFrequency(3),
        Quantity::PassiveKineticEnergy,
    ];
    for name in ["paper-ss", "paper-clamped", "validation"] {
        let s = modes(name).bare(0.0);
        let (_, rows) = exact_sensitivities(&s, &At::Freq { freq_hz: 80.0 }, &qs).unwrap();
        let el = |key: &str, q: usize| {
            rows.iter().find(|r| r.key == key).unwrap().elasticities[q].unwrap()
        };
        for q in 0..3 {
            for (key, want) in [
                ("beam.youngs_modulus", 0.5),
                ("beam.density", -0.5),
                ("beam.thickness", 1.0),
                ("beam.length", -2.0),
                ("beam.width", 0.0),
                ("excitation.pressure", 0.0),
            ] {
                let got = el(key, q);
                assert!((got - want).abs() < 1e-12, "{name} f{} {key}: {got}", q + 1);
            }
        }
        assert!((el("excitation.pressure", 3) - 2.0).abs() < 1e-12);
    }
    let s = modes("paper-ss");
    let qs = [Quantity::PassiveLossFactor, Quantity::MaxLossFactor];
    let (_, rows) = exact_sensitivities(&s, &At::Freq { freq_hz: 150.0 }, &qs).unwrap();
    let p = rows
        .iter()
        .find(|r| r.key == "excitation.pressure")
        .unwrap();
    for e in &p.elasticities {
        assert!(e.unwrap().abs() < 1e-12, "{e:?}");
    }
}

/// With the finite elements (the default), paper-ss's sound power is smooth where
/// the patch start crosses the element node at xi 0.3 (its nominal value; the jump
/// once seen there was `evaluate` applying the assumed-mode radiator to the element
/// dofs): the differences converge and the study adds no note about it.
#[test]
fn the_patch_start_crossing_a_node_is_smooth() {
    let s = builtin("paper-ss").unwrap();
    assert_eq!(s.discretization.method, Method::Elements);
    let at = At::Freq { freq_hz: 140.0 };
    let q = [Quantity::PassiveSoundPower, Quantity::NaturalFrequency(1)];
    let l = |t: f64| {
        let mut u = s.clone();
        u.patches[0].start += t;
        evaluate(&u, &at, &q).unwrap()
    };
    let (lo, hi) = (l(-1e-6), l(1e-6));
    assert!((hi[0] / lo[0]).ln().abs() < 1e-4, "a jump: {lo:?} {hi:?}");
    let st = sensitivities(&s, &at, &q, &Options::default()).unwrap();
    let row = st
        .inputs
        .iter()
        .find(|i| i.key == "patch[1].start")
        .unwrap();
    assert!(
        !row.notes.iter().any(|n| n.contains("not smooth")),
        "{:?}",
        row.notes
    );
}
