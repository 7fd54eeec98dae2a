//! Sensitivities against closed forms, sum rules of dimensional analysis, and a
//! second step size.

use acld_core::scenarios::builtin;
use acld_core::Scenario;
use acld_sensitivity::{evaluate, sensitivities, slide, At, InputKind, Options, Quantity, Study};
use common::el;

mod common;

const FREQS: [Quantity; 3] = [
    Quantity::NaturalFrequency(1),
    Quantity::NaturalFrequency(2),
    Quantity::NaturalFrequency(3),
];

fn at() -> At {
    At::Freq { freq_hz: 80.0 }
}

/// Bare beam: f ~ h_b sqrt(E_b / rho_b) / a^2, independent of the width.
#[test]
fn bare_beam_frequencies_scale_as_the_closed_form() {
    for name in ["paper-ss", "paper-clamped", "validation"] {
        let s = builtin(name).unwrap().bare(0.0);
        let st = sensitivities(&s, &at(), &FREQS, &Options::default()).unwrap();
        for q in 0..3 {
            for (key, want) in [
                ("beam.youngs_modulus", 0.5),
                ("beam.density", -0.5),
                ("beam.thickness", 1.0),
                ("beam.length", -2.0),
                ("beam.width", 0.0),
            ] {
                let got = el(&st, key, q);
                assert!(
                    (got - want).abs() < 1e-6,
                    "{name} f{} {key}: {got} vs {want}",
                    q + 1
                );
            }
        }
    }
}

fn sum(st: &Study, keys: &[&str], weights: &[f64], q: usize) -> f64 {
    keys.iter()
        .zip(weights)
        .map(|(k, w)| w * el(st, k, q))
        .sum()
}

/// Treated beam: scaling every modulus by s (and, for Eq. 24, the modulus's own
/// time scale omega_hat by sqrt(s)) scales every frequency by sqrt(s); scaling every
/// density by s (omega_hat by 1/sqrt(s)) by 1/sqrt(s); scaling every length by s
/// (positions in xi fixed, omega_hat by 1/s) by 1/s.
#[test]
fn treated_beam_sum_rules() {
    let moduli = [
        "beam.youngs_modulus",
        "patch[1].piezo.youngs_modulus",
        "patch[1].viscoelastic.modulus.kappa",
        "patch[1].viscoelastic.modulus.omega_hat",
    ];
    let densities = [
        "beam.density",
        "patch[1].piezo.density",
        "patch[1].viscoelastic.density",
        "patch[1].viscoelastic.modulus.omega_hat",
    ];
    let lengths = [
        "beam.length",
        "beam.width",
        "beam.thickness",
        "patch[1].viscoelastic.thickness",
        "patch[1].piezo.thickness",
        "patch[1].viscoelastic.modulus.omega_hat",
    ];
    for name in ["paper-ss", "validation", "paper-cantilever"] {
        let s = builtin(name).unwrap();
        let st = sensitivities(&s, &at(), &FREQS, &Options::default()).unwrap();
        for q in 0..3 {
            let m = sum(&st, &moduli, &[1.0, 1.0, 1.0, 0.5], q);
            let d = sum(&st, &densities, &[1.0, 1.0, 1.0, -0.5], q);
            let l = sum(&st, &lengths, &[1.0, 1.0, 1.0, 1.0, 1.0, -1.0], q);
            assert!((m - 0.5).abs() < 1e-6, "{name} f{}: moduli sum {m}", q + 1);
            assert!(
                (d + 0.5).abs() < 1e-6,
                "{name} f{}: densities sum {d}",
                q + 1
            );
            assert!((l + 1.0).abs() < 1e-6, "{name} f{}: lengths sum {l}", q + 1);
            // Not a trivial rule: the patch's share is visible.
            assert!(el(&st, "beam.youngs_modulus", q) < 0.499, "{name}");
        }
    }
}

/// Constant modulus: no time scale, so E_b + E_c + G' sums to 1/2 alone. The loss
/// factors are dimensionless: scaling every modulus by s and the frequency by sqrt(s)
/// leaves them unchanged, so sum(d ln eta / d ln moduli) = -1/2 d ln eta / d ln f.
#[test]
fn constant_modulus_sum_rules() {
    let mut s = builtin("paper-ss").unwrap();
    s.patches[0].viscoelastic.modulus = acld_core::viscoelastic::ModulusModel::Constant(
        acld_core::viscoelastic::ConstantModulus::new(8e5, 0.8).unwrap(),
    );
    let qs = [
        Quantity::NaturalFrequency(1),
        Quantity::NaturalFrequency(2),
        Quantity::PassiveLossFactor,
        Quantity::MaxLossFactor,
    ];
    let f: f64 = 90.0;
    let st = sensitivities(&s, &At::Freq { freq_hz: f }, &qs, &Options::default()).unwrap();
    let moduli = [
        "beam.youngs_modulus",
        "patch[1].piezo.youngs_modulus",
        "patch[1].viscoelastic.modulus.storage",
    ];
    for q in 0..2 {
        let m = sum(&st, &moduli, &[1.0; 3], q);
        assert!((m - 0.5).abs() < 1e-6, "f{}: {m}", q + 1);
    }
    // d ln eta / d ln f by a central difference in the frequency.
    let h: f64 = 1e-4;
    let up = evaluate(
        &s,
        &At::Freq {
            freq_hz: f * h.exp(),
        },
        &qs,
    )
    .unwrap();
    let dn = evaluate(
        &s,
        &At::Freq {
            freq_hz: f * (-h).exp(),
        },
        &qs,
    )
    .unwrap();
    for q in 2..4 {
        let dlnf = (up[q].ln() - dn[q].ln()) / (2.0 * h);
        let m = sum(&st, &moduli, &[1.0; 3], q);
        assert!(
            (m + 0.5 * dlnf).abs() < 1e-5 * (1.0 + dlnf.abs()),
            "{}: moduli sum {m} vs -dlnf/2 {}",
            qs[q].key(),
            -0.5 * dlnf
        );
        // The loss factors do not depend on the pressure; KE would scale as p^2.
        assert!(el(&st, "excitation.pressure", q).abs() < 1e-8);
    }
}

/// Linearity in the load: KE ~ p^2, |V| at the maximum ~ p, loss factors independent;
/// |V| ~ 1/d31 (the control force is d31 E_c b V ...), frequencies independent of both.
#[test]
fn load_and_d31_scalings() {
    let s = builtin("paper-ss").unwrap();
    let qs = [
        Quantity::NaturalFrequency(1),
        Quantity::PassiveLossFactor,
        Quantity::MaxLossFactor,
        Quantity::MaxVoltage(1),
        Quantity::PassiveKineticEnergy,
    ];
    let st = sensitivities(&s, &At::Freq { freq_hz: 150.0 }, &qs, &Options::default()).unwrap();
    let p = |q| el(&st, "excitation.pressure", q);
    let d = |q| el(&st, "patch[1].piezo.d31", q);
    for (q, want_p, want_d) in [
        (0, 0.0, 0.0),
        (1, 0.0, 0.0),
        (2, 0.0, 0.0),
        (3, 1.0, -1.0),
        (4, 2.0, 0.0),
    ] {
        assert!(
            (p(q) - want_p).abs() < 1e-6,
            "{} vs pressure: {}",
            qs[q].key(),
            p(q)
        );
        assert!(
            (d(q) - want_d).abs() < 1e-6,
            "{} vs d31: {}",
            qs[q].key(),
            d(q)
        );
    }
    // +-10% of the pressure: KE changes by 20 log10(1.1) dB exactly.
    let row = st
        .inputs
        .iter()
        .find(|i| i.key == "excitation.pressure")
        .unwrap();
    let ke = &row.effects[4];
    let nominal = st.quantities[4].nominal;
    assert!((ke.high.unwrap() - nominal - 20.0 * 1.1f64.log10()).abs() < 1e-9);
    assert!((ke.low.unwrap() - nominal - 20.0 * 0.9f64.log10()).abs() < 1e-9);
}

/// Step study: the central differences agree between steps 1e-3 and 3e-4 to 1e-6
/// (relative to max(1, |S|)) for every input and every smooth quantity.
#[test]
fn second_step_size_agrees() {
    // The assumed modes: with the elements, the sound power jumps where the patch
    // end crosses an element node (paper-ss: xi 0.3, see tests/complex_step.rs).
    let mut s = builtin("paper-ss").unwrap();
    s.discretization.method = acld_core::layout::Method::Modes;
    let qs = acld_sensitivity::default_quantities(&s);
    let at = At::Freq { freq_hz: 100.0 };
    let a = sensitivities(
        &s,
        &at,
        &qs,
        &Options {
            step: 1e-3,
            ..Options::default()
        },
    )
    .unwrap();
    let b = sensitivities(
        &s,
        &at,
        &qs,
        &Options {
            step: 3e-4,
            ..Options::default()
        },
    )
    .unwrap();
    for (ra, rb) in a.inputs.iter().zip(&b.inputs) {
        for (q, (ea, eb)) in ra.effects.iter().zip(&rb.effects).enumerate() {
            match (ea.elasticity, eb.elasticity) {
                (Some(x), Some(y)) => {
                    let tol = 1e-6 * 1f64.max(x.abs());
                    assert!(
                        (x - y).abs() < tol,
                        "{} / {}: {x} (1e-3) vs {y} (3e-4)",
                        ra.key,
                        qs[q].key()
                    );
                }
                (None, None) => {}
                other => panic!("{} / {}: {other:?}", ra.key, qs[q].key()),
            }
        }
    }
}

/// A patch at the clamped end: start - step is out of range, so the one-sided formula
/// is used; it agrees with a central difference of a patch moved inwards by a hair.
/// The -1 mm end of the range is reported out of range, not a panic.
#[test]
fn position_at_a_bound_is_one_sided_and_out_of_range_is_reported() {
    let s = builtin("validation").unwrap();
    let st = sensitivities(&s, &at(), &FREQS, &Options::default()).unwrap();
    let row = st
        .inputs
        .iter()
        .find(|i| i.key == "patch[1].start")
        .unwrap();
    assert_eq!(row.kind, InputKind::Position);
    assert!(row.one_sided);
    assert!(row.effects[0].low.is_none());
    assert!(row.effects[0].high.is_some());
    assert!(
        row.notes
            .iter()
            .any(|n| n.contains("low end") && n.contains("patch[1].start")),
        "{:?}",
        row.notes
    );
    // Direct check: ln f1 at xi1 = 0, 2e-4, and the slope per mm.
    let f = |xi: f64| {
        let t = s.clone().with_patch_extents(&[(xi, 0.4)]).unwrap();
        evaluate(&t, &at(), &[Quantity::NaturalFrequency(1)]).unwrap()[0].ln()
    };
    let d = 1e-4;
    let slope = (f(2.0 * d) - f(0.0)) / (2.0 * d) / (s.beam.length * 1e3);
    let got = row.effects[0].elasticity.unwrap();
    // The forward difference is first order: agreement to its truncation error.
    assert!((got - slope).abs() < 0.01 * got.abs(), "{got} vs {slope}");
}

#[test]
fn bad_options_and_quantities_are_errors() {
    let s = builtin("paper-ss").unwrap();
    let q = [Quantity::NaturalFrequency(1)];
    let o = Options::default();
    assert!(sensitivities(&s, &At::Freq { freq_hz: -1.0 }, &q, &o).is_err());
    assert!(sensitivities(
        &s,
        &At::Band {
            from_hz: 100.0,
            to_hz: 50.0,
            points: 5
        },
        &q,
        &o
    )
    .is_err());
    assert!(sensitivities(&s, &at(), &q, &Options { step: 0.0, ..o }).is_err());
    assert!(sensitivities(&s, &at(), &[Quantity::MaxVoltage(2)], &o).is_err());
    let bare: Scenario = s.bare(0.0);
    assert!(sensitivities(&bare, &at(), &[Quantity::MaxLossFactor], &o).is_err());
}

/// The slide study reproduces the numbers of issue 20 at both ends.
#[test]
fn slide_matches_direct_evaluation() {
    let s = builtin("validation").unwrap();
    let rows = slide(&s, &[0.0, 0.3]).unwrap();
    for r in &rows {
        let t = s
            .clone()
            .with_patch_extents(&[(r.start_xi, r.end_xi)])
            .unwrap();
        let v = evaluate(
            &t,
            &at(),
            &[Quantity::NaturalFrequency(1), Quantity::NaturalFrequency(2)],
        )
        .unwrap();
        assert_eq!((v[0], v[1]), (r.f1_hz, r.f2_hz));
        assert!((r.end_xi - r.start_xi - 0.4).abs() < 1e-12);
    }
}
