//! The passive sound power as a sensitivity quantity: exact scalings (the load, the
//! air's density, every modulus and density together), and the study's fourth-order
//! differences against plain second-order differences of `evaluate` at another step.

use acld_core::scenarios::builtin;
use acld_core::Scenario;
use acld_sensitivity::{evaluate, inputs, sensitivities, At, InputKind, Options, Quantity};
use common::el;

mod common;

const QS: [Quantity; 2] = [Quantity::PassiveKineticEnergy, Quantity::PassiveSoundPower];

/// The paper's beams treated, and bare.
fn cases() -> Vec<(String, Scenario)> {
    let mut v = Vec::new();
    for name in ["paper-ss", "paper-clamped", "validation"] {
        let s = builtin(name).unwrap();
        v.push((format!("{name} bare"), s.bare(0.0)));
        v.push((name.to_string(), s));
    }
    v
}

/// The response is linear in the load: W ~ p^2 (elasticity 2, and +-10% of the
/// pressure changes the level by 20 log10(1.1) and 20 log10(0.9) dB).
#[test]
fn sound_power_scales_as_the_load_squared() {
    for (name, s) in cases() {
        let st = sensitivities(&s, &At::Freq { freq_hz: 150.0 }, &QS, &Options::default()).unwrap();
        assert_eq!(st.quantities[1].key, "sound_power_passive_db");
        assert_eq!(st.quantities[1].unit, "dB re 1e-12 W");
        let e = el(&st, "excitation.pressure", 1);
        assert!((e - 2.0).abs() < 1e-6, "{name}: {e}");
        let row = st
            .inputs
            .iter()
            .find(|i| i.key == "excitation.pressure")
            .unwrap();
        let nominal = st.quantities[1].nominal;
        let w = &row.effects[1];
        assert!((w.high.unwrap() - nominal - 20.0 * 1.1f64.log10()).abs() < 1e-9);
        assert!((w.low.unwrap() - nominal - 20.0 * 0.9f64.log10()).abs() < 1e-9);
    }
}

/// Eq. 25 is linear in the air's density (no fluid loading on the beam): doubling
/// rho0 doubles W and leaves the kinetic energy as it is.
#[test]
fn sound_power_is_linear_in_the_air_density() {
    for (name, s) in cases() {
        let at = At::Freq { freq_hz: 230.0 };
        let base = evaluate(&s, &at, &QS).unwrap();
        let mut dense = s.clone();
        dense.air.density *= 2.0;
        let twice = evaluate(&dense, &at, &QS).unwrap();
        assert!((twice[1] / base[1] - 2.0).abs() < 1e-12, "{name}");
        assert_eq!(twice[0], base[0], "{name}");
    }
}

/// At a fixed frequency, every modulus and every density scaled by `s` scales the
/// dynamic stiffness by `s` (the Eq. 24 modulus is `kappa` times a function of
/// `omega / omega_hat`; `c1` and `alpha` are unchanged), so `q ~ 1/s`: the sound
/// power goes as `s^-2` and the host's kinetic energy as `s^-1`.
#[test]
fn moduli_and_densities_sum_rule() {
    for (name, s) in cases() {
        let st = sensitivities(&s, &At::Freq { freq_hz: 120.0 }, &QS, &Options::default()).unwrap();
        let mut keys = vec!["beam.youngs_modulus".to_string(), "beam.density".into()];
        for k in 1..=s.patches.len() {
            for f in [
                "piezo.youngs_modulus",
                "piezo.density",
                "viscoelastic.density",
                "viscoelastic.modulus.kappa",
            ] {
                keys.push(format!("patch[{k}].{f}"));
            }
        }
        for (q, want) in [(0, -1.0), (1, -2.0)] {
            let sum: f64 = keys.iter().map(|k| el(&st, k, q)).sum();
            assert!(
                (sum - want).abs() < 1e-6,
                "{name} {}: {sum} vs {want}",
                QS[q].key()
            );
        }
        // Not trivially so: the beam's modulus alone is not the whole answer.
        assert!(
            (el(&st, "beam.youngs_modulus", 1) + 2.0).abs() > 1e-3,
            "{name}"
        );
    }
}

/// The study's fourth-order central differences (step 1e-3) against plain
/// second-order ones of `evaluate` with step 1e-4, for every input, at one
/// frequency and over a band.
#[test]
fn sound_power_sensitivity_matches_finite_differences() {
    // The assumed modes: with the elements, the sound power jumps where the patch
    // end crosses an element node (paper-ss: xi 0.3, see tests/complex_step.rs).
    let mut s = builtin("paper-ss").unwrap();
    s.discretization.method = acld_core::layout::Method::Modes;
    for at in [
        At::Freq { freq_hz: 140.0 },
        At::Band {
            from_hz: 100.0,
            to_hz: 300.0,
            points: 5,
        },
    ] {
        let st = sensitivities(&s, &at, &QS, &Options::default()).unwrap();
        let h = 1e-4;
        for input in inputs(&s) {
            let p0 = input.get(&s);
            if input.kind == InputKind::Relative && p0 == 0.0 {
                // beam.loss_factor = 0: no relative sensitivity, and the study says so.
                let row = st.inputs.iter().find(|i| i.key == input.key).unwrap();
                assert_eq!(row.effects[1].elasticity, None, "{}", input.key);
                continue;
            }
            let (up, dn, scale) = match input.kind {
                InputKind::Relative => (p0 * f64::exp(h), p0 * f64::exp(-h), 1.0),
                InputKind::Position => (p0 + h, p0 - h, 1.0 / (s.beam.length * 1e3)),
            };
            let (Ok(a), Ok(b)) = (
                evaluate(&input.set(&s, up), &at, &QS),
                evaluate(&input.set(&s, dn), &at, &QS),
            ) else {
                continue;
            };
            let want = (a[1].ln() - b[1].ln()) / (2.0 * h) * scale;
            let got = el(&st, &input.key, 1);
            assert!(
                (got - want).abs() < 1e-6 * want.abs().max(1.0),
                "{:?} {}: {got} vs {want}",
                at,
                input.key
            );
        }
    }
}
