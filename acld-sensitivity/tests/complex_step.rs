//! The shipped differences against complex-step derivatives.

use acld_core::layout::{Method, PointForce};
use acld_core::scenarios::builtin;
use acld_core::viscoelastic::{ConstantModulus, Ghm, GhmTerm, ModulusModel, PaperEq24};
use acld_core::Scenario;
use acld_sensitivity::exact::exact_sensitivities;
use acld_sensitivity::{default_quantities, sensitivities, At, Options};

fn modes(name: &str) -> Scenario {
    let mut s = builtin(name).unwrap();
    s.discretization.method = Method::Modes;
    s
}

fn mismatches(s: &Scenario, at: &At, step: f64) -> Vec<String> {
    let qs = default_quantities(s);
    let (_, rows) = exact_sensitivities(s, at, &qs).unwrap();
    let st = sensitivities(s, at, &qs, &Options { step, ..Options::default() }).unwrap();
    let mut out = Vec::new();
    for (r, e) in st.inputs.iter().zip(&rows) {
        assert_eq!(r.key, e.key);
        for (i, q) in qs.iter().enumerate() {
            let (x, y) = (r.effects[i].elasticity, e.elasticities[i]);
            let bad = match (x, y) {
                (Some(x), Some(y)) => (x - y).abs() > 1e-6 * 1f64.max(x.abs()),
                _ => true,
            };
            if bad {
                out.push(format!("{} / {} (one-sided {}): shipped {x:?} exact {y:?}", r.key, q.key(), r.one_sided));
            }
        }
    }
    out
}

fn variants() -> Vec<(String, Scenario)> {
    let mut v: Vec<(String, Scenario)> = ["paper-ss", "paper-clamped", "paper-cantilever", "validation"]
        .iter()
        .map(|n| (n.to_string(), modes(n)))
        .collect();
    let base = modes("paper-ss");
    let mut s = base.clone();
    s.beam.loss_factor = 0.01;
    s.excitation.point_forces.push(PointForce { at: 0.37, force: 0.5, phase_deg: 30.0 });
    v.push(("eta_b + point force".into(), s));
    let mut s = base.clone();
    s.patches[0].viscoelastic.modulus = ModulusModel::Constant(ConstantModulus::new(8e5, 0.8).unwrap());
    v.push(("constant".into(), s));
    let mut s = base.clone();
    s.patches[0].viscoelastic.modulus =
        ModulusModel::Fractional(acld_core::fractional::Fractional::new(3e5, 3e7, 0.5, 1e-5).unwrap());
    v.push(("fractional".into(), s));
    let mut s = base.clone();
    let mut g = Ghm::from_eq24(&PaperEq24::ISD112);
    g.terms.push(GhmTerm { alpha: 2.0, zeta: 1.5, omega_hat: 3e3 });
    s.patches[0].viscoelastic.modulus = ModulusModel::Ghm(g);
    v.push(("ghm".into(), s));
    let s = base.clone().with_patch_extents(&[(0.1, 0.35), (0.55, 0.8)]).unwrap();
    v.push(("two patches".into(), s));
    v
}

#[test]
fn probe() {
    for (name, s) in variants() {
        for at in [At::Freq { freq_hz: 100.0 }, At::Freq { freq_hz: 700.0 }, At::Band { from_hz: 50.0, to_hz: 400.0, points: 5 }] {
            for step in [1e-3] {
                for m in mismatches(&s, &at, step) {
                    println!("{name} {at:?} {step:e}: {m}");
                }
            }
        }
    }
}

#[test]
fn probe2() {
    let (_, s) = variants().into_iter().nth(4).unwrap();
    for f in [50.0, 137.5, 225.0, 312.5, 400.0] {
        let at = At::Freq { freq_hz: f };
        let qs = [acld_sensitivity::Quantity::MaxVoltage(1), acld_sensitivity::Quantity::MaxLossFactor];
        let (nom, rows) = exact_sensitivities(&s, &at, &qs).unwrap();
        let r = rows.iter().find(|r| r.key == "patch[1].start").unwrap();
        print!("{f}: V {:e} exact {:?}", nom[0], r.elasticities);
        for step in [1e-3, 1e-4, 1e-5] {
            let st = sensitivities(&s, &at, &qs, &Options { step, ..Options::default() }).unwrap();
            let i = st.inputs.iter().find(|i| i.key == "patch[1].start").unwrap();
            print!(" | {step:e}: {:?} {:?}", i.effects[0].elasticity, i.effects[1].elasticity);
        }
        println!();
    }
}
