//! The inputs of the fractional and GHM moduli (issue 18's models) and of point
//! forces: at one frequency the response sees the modulus only through G(omega),
//! so scaling a model's moduli together is the same as scaling a constant
//! modulus equal to G(omega) at that frequency (a different model, one number).

use acld_core::layout::PointForce;
use acld_core::scenarios::builtin;
use acld_core::temperature::{TemperatureShift, Wlf};
use acld_core::viscoelastic::{
    ConstantModulus, Fractional, Ghm, GhmTerm, ModulusModel, ShearModulus,
};
use acld_core::Scenario;
use acld_sensitivity::{inputs, sensitivities, At, InputKind, Options, Quantity, Study};
use common::el;
use std::f64::consts::PI;

mod common;

const F_HZ: f64 = 120.0;

fn qs() -> [Quantity; 4] {
    [
        Quantity::PassiveLossFactor,
        Quantity::MaxLossFactor,
        Quantity::MaxVoltage(1),
        Quantity::PassiveKineticEnergy,
    ]
}

fn with_modulus(m: ModulusModel) -> Scenario {
    let mut s = builtin("paper-ss").unwrap();
    s.patches[0].viscoelastic.modulus = m;
    s
}

/// The constant modulus equal to `m` at `F_HZ` (and the scale sensitivities of it).
fn constant_twin(m: &dyn ShearModulus) -> Study {
    let g = m.modulus(2.0 * PI * F_HZ);
    let s = with_modulus(ModulusModel::Constant(
        ConstantModulus::new(g.re, g.im / g.re).unwrap(),
    ));
    sensitivities(&s, &At::Freq { freq_hz: F_HZ }, &qs(), &Options::default()).unwrap()
}

/// Fractional: d/d ln g0 + d/d ln g_inf = d/d ln storage of the constant twin,
/// for every quantity at the frequency; a WLF-shifted model lists the same keys.
#[test]
fn fractional_scale_is_the_constant_twins_storage() {
    let frac = Fractional::new(3.504e5, 3.062e9, 0.675, 8.230e-9).unwrap();
    let s = with_modulus(ModulusModel::Fractional(frac));
    let at = At::Freq { freq_hz: F_HZ };
    let st = sensitivities(&s, &at, &qs(), &Options::default()).unwrap();
    let twin = constant_twin(&frac);
    for q in 0..qs().len() {
        let sum = el(&st, "patch[1].viscoelastic.modulus.g0", q)
            + el(&st, "patch[1].viscoelastic.modulus.g_inf", q);
        let want = el(&twin, "patch[1].viscoelastic.modulus.storage", q);
        assert!(
            (sum - want).abs() < 1e-6 * (1.0 + want.abs()),
            "{}: {sum} vs {want}",
            qs()[q].key()
        );
        // tau and alpha move G too: their rows exist and are finite.
        for k in ["alpha", "tau"] {
            assert!(el(&st, &format!("patch[1].viscoelastic.modulus.{k}"), q).is_finite());
        }
    }
    let shifted = ModulusModel::Fractional(frac)
        .with_shift(TemperatureShift::Wlf(Wlf {
            c1: 8.86,
            c2: 101.6,
            t_ref_c: 20.0,
        }))
        .unwrap();
    let keys = |s: &Scenario| inputs(s).into_iter().map(|i| i.key).collect::<Vec<_>>();
    assert_eq!(keys(&with_modulus(shifted)), keys(&s));
}

/// GHM: d/d ln g0 = d/d ln storage of the constant twin; every term's parameters
/// are inputs, numbered from 1.
#[test]
fn ghm_g0_is_the_constant_twins_storage() {
    let ghm = Ghm::new(
        5e5,
        vec![
            GhmTerm {
                alpha: 3.0,
                zeta: 4.0,
                omega_hat: 1e4,
            },
            GhmTerm {
                alpha: 2.0,
                zeta: 1.5,
                omega_hat: 1e3,
            },
        ],
    )
    .unwrap();
    let s = with_modulus(ModulusModel::Ghm(ghm.clone()));
    let st = sensitivities(&s, &At::Freq { freq_hz: F_HZ }, &qs(), &Options::default()).unwrap();
    let twin = constant_twin(&ghm);
    for q in 0..qs().len() {
        let got = el(&st, "patch[1].viscoelastic.modulus.g0", q);
        let want = el(&twin, "patch[1].viscoelastic.modulus.storage", q);
        assert!(
            (got - want).abs() < 1e-6 * (1.0 + want.abs()),
            "{}: {got} vs {want}",
            qs()[q].key()
        );
        for t in 1..=2 {
            for k in ["alpha", "zeta", "omega_hat"] {
                let key = format!("patch[1].viscoelastic.modulus.terms[{t}].{k}");
                assert!(el(&st, &key, q).is_finite(), "{key}");
            }
        }
    }
}

/// A point force: KE scales as its amplitude squared when it is the only load
/// (d ln KE / d ln F = 2), and its position is a position input.
#[test]
fn point_force_amplitude_and_position() {
    let mut s = builtin("paper-ss").unwrap();
    s.excitation.pressure = 0.0;
    s.excitation.point_forces = vec![PointForce {
        at: 0.2,
        force: 0.5,
        phase_deg: 0.0,
    }];
    let q = [Quantity::PassiveKineticEnergy, Quantity::PassiveLossFactor];
    let st = sensitivities(&s, &At::Freq { freq_hz: F_HZ }, &q, &Options::default()).unwrap();
    let ke = el(&st, "excitation.point_force[1].force", 0);
    assert!((ke - 2.0).abs() < 1e-9, "{ke}");
    let row = st
        .inputs
        .iter()
        .find(|i| i.key == "excitation.point_force[1].at")
        .unwrap();
    assert_eq!(row.kind, InputKind::Position);
    assert!(row.effects[0].elasticity.unwrap().abs() > 0.0);
}
