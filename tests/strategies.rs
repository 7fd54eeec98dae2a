//! The response-minimizing strategies: minimum KE / sound power / displacement,
//! with and without voltage limits.
#![cfg(feature = "multi")]

use acld::core::{c64, scenarios, Layout};
use acld::evaluate::{Evaluator, EvaluatorOptions};
use acld::strategies::{self, Method, Objective};
use acld_testkit::Rng;

fn evaluator(patches: &[(f64, f64)], vmax: Option<f64>) -> Evaluator {
    let sc = scenarios::builtin("paper-ss")
        .unwrap()
        .with_patch_extents(patches)
        .unwrap()
        .with_max_voltage(vmax);
    let layout = Layout::new(sc).unwrap();
    Evaluator::new(&layout, EvaluatorOptions::default())
        .unwrap()
        .with_strategies(&[
            Objective::KineticEnergy,
            Objective::SoundPower,
            Objective::Displacement(0.3),
        ])
        .unwrap()
}

const FREQS: [f64; 6] = [23.0, 40.0, 70.0, 155.0, 200.0, 610.0];

#[test]
fn min_ke_never_loses_on_ke() {
    let mut rng = Rng::new(0x9e3779b97f4a7c15);
    for patches in [vec![(0.1, 0.3)], vec![(0.1, 0.3), (0.55, 0.8)]] {
        for vmax in [None, Some(100.0), Some(2.0), Some(0.3)] {
            let ev = evaluator(&patches, vmax);
            let mut ws = ev.workspace();
            for f in FREQS {
                let p = ev.evaluate_with(f, &mut ws).unwrap();
                let Some(best) = p.strategies.result("min_ke") else {
                    panic!(
                        "min_ke failed at {f} Hz, vmax {vmax:?}: {:?}",
                        p.strategies.by_key("min_ke")
                    )
                };
                let ke = best.kinetic_energy_db;
                for (strategy, o) in p.strategies.all() {
                    let name = strategy.key();
                    if name == "paper" && vmax.is_some() {
                        continue; // the paper's rule ignores the limits
                    }
                    if let Some(r) = o.as_ref() {
                        assert!(
                            ke <= r.kinetic_energy_db + 1e-7,
                            "{f} Hz vmax {vmax:?}: min_ke {ke} dB > {name} {} dB",
                            r.kinetic_energy_db
                        );
                    }
                }
                if let Some(l) = vmax {
                    for v in &best.voltages {
                        assert!(
                            v.abs <= l * (1.0 + 1e-12) + 1e-9,
                            "limit broken: {} > {l}",
                            v.abs
                        );
                    }
                }
                // Random feasible voltages (within the limit, or within 3x the optimum).
                let r = vmax.unwrap_or_else(|| {
                    3.0 * best.voltages.iter().map(|v| v.abs).fold(1e-3, f64::max)
                });
                ev.respond(f, &mut ws).unwrap();
                for _ in 0..200 {
                    let v: Vec<c64> = (0..patches.len()).map(|_| rng.disc(r)).collect();
                    let m = ev.measure_voltages(&mut ws, &v);
                    assert!(
                        ke <= m.kinetic_energy_db + 1e-7,
                        "{f} Hz vmax {vmax:?}: random {:?} gives {} dB < min_ke {ke} dB",
                        v,
                        m.kinetic_energy_db
                    );
                }
            }
        }
    }
}

#[test]
fn min_power_never_loses_on_sound_power() {
    for patches in [vec![(0.1, 0.3)], vec![(0.1, 0.3), (0.55, 0.8)]] {
        for vmax in [None, Some(1.0)] {
            let ev = evaluator(&patches, vmax);
            let mut ws = ev.workspace();
            for f in FREQS {
                let p = ev.evaluate_with(f, &mut ws).unwrap();
                let best = p.strategies.result("min_power").unwrap();
                let w = best.sound_power_db.unwrap();
                for (strategy, o) in p.strategies.all() {
                    let name = strategy.key();
                    if name == "paper" && vmax.is_some() {
                        continue;
                    }
                    if let Some(r) = o.as_ref() {
                        assert!(w <= r.sound_power_db.unwrap() + 1e-7, "{f} Hz {name}");
                    }
                }
            }
        }
    }
}

/// `Q` by polarization reproduces the measure at arbitrary `z`, and the closed form
/// is a stationary point that no perturbation improves.
#[test]
fn closed_form_is_the_unconstrained_minimum() {
    let mut rng = Rng::new(12345);
    let patches = [(0.1, 0.3), (0.55, 0.8)];
    let ev = evaluator(&patches, None);
    let mut ws = ev.workspace();
    for f in FREQS {
        ev.respond(f, &mut ws).unwrap();
        let model = ev.model();
        let omega = 2.0 * std::f64::consts::PI * f;
        let tws = ev.treated_workspace(&ws);
        let q = strategies::quadratic(model, tws, None, Objective::KineticEnergy).unwrap();
        // Polarization is exact: z^H Q z = KE(T z) at random voltages.
        for _ in 0..20 {
            let v: Vec<c64> = (0..2).map(|_| rng.disc(10.0)).collect();
            let direct = model.kinetic_energy(omega, &tws.response().amplitudes(&v));
            let form = q.value(&v);
            assert!(
                (direct - form).abs() <= 1e-9 * direct.abs().max(q.at(2, 2).re),
                "{f} Hz: KE {direct} vs form {form}"
            );
        }
        let (v, method) = q.minimize(None).unwrap();
        assert_eq!(method, Method::ClosedForm);
        // Gradient zero relative to its scale.
        let g = q.gradient(&v);
        let scale: f64 = (0..2).map(|i| q.at(i, 2).norm()).fold(0.0, f64::max);
        for gi in &g {
            assert!(
                gi.norm() <= 1e-8 * scale,
                "{f} Hz: gradient {gi} vs {scale}"
            );
        }
        // Brute force: a grid of perturbations never goes lower.
        let j0 = q.value(&v);
        let step = v.iter().map(|x| x.norm()).fold(1e-6, f64::max);
        for k in 0..2 {
            for h in [1e-3, 1e-2, 1e-1, 1.0] {
                for ph in 0..8 {
                    let mut w = v.clone();
                    w[k] += c64::from_polar(h * step, ph as f64 * std::f64::consts::FRAC_PI_4);
                    assert!(
                        q.value(&w) >= j0 - 1e-12 * q.at(2, 2).re,
                        "{f} Hz: perturbation lowers J"
                    );
                }
            }
        }
        // And it matches the measured KE of the evaluator's min_ke.
        let p = ev.evaluate_with(f, &mut ws).unwrap();
        let r = p.strategies.result("min_ke").unwrap();
        for (a, b) in r.voltages.iter().zip(&v) {
            assert!((c64::new(a.re, a.im) - b).norm() <= 1e-9 * b.norm().max(1e-9));
        }
    }
}

/// With limits: feasible to 1e-9, and no worse than the best of 2000 random
/// feasible points, including on the limit's boundary.
#[test]
fn constrained_minimum_is_feasible_and_beats_samples() {
    let mut rng = Rng::new(777);
    let patches = [(0.05, 0.2), (0.4, 0.6), (0.7, 0.9)];
    for vmax in [0.5, 2.0, 20.0] {
        let ev = evaluator(&patches, Some(vmax));
        let mut ws = ev.workspace();
        for f in FREQS {
            ev.respond(f, &mut ws).unwrap();
            let rad = Some(ev.radiation_workspace(&ws));
            for obj in [
                Objective::KineticEnergy,
                Objective::SoundPower,
                Objective::Displacement(0.3),
            ] {
                let q =
                    strategies::quadratic(ev.model(), ev.treated_workspace(&ws), rad, obj).unwrap();
                let lim = vec![vmax; 3];
                let (v, _) = q.minimize(Some(&lim)).unwrap();
                for x in &v {
                    assert!(
                        x.norm() <= vmax + 1e-9,
                        "{obj:?}: |V| {} > {vmax}",
                        x.norm()
                    );
                }
                let j = q.value(&v);
                let tol = 1e-9 * q.at(3, 3).re.abs().max(j.abs());
                for s in 0..2000 {
                    let w: Vec<c64> = (0..3)
                        .map(|_| {
                            if s % 2 == 0 {
                                rng.disc(vmax)
                            } else {
                                c64::from_polar(vmax, 6.3 * rng.uniform())
                            }
                        })
                        .collect();
                    assert!(
                        j <= q.value(&w) + tol,
                        "{obj:?} {f} Hz vmax {vmax}: {j} > {}",
                        q.value(&w)
                    );
                }
            }
        }
    }
}

#[test]
fn singular_minimum_is_a_typed_error() {
    // |w(xi)|^2 is rank one: with two patches and no limit, Q_VV is singular.
    let ev = evaluator(&[(0.1, 0.3), (0.55, 0.8)], None);
    let p = ev.evaluate(200.0).unwrap();
    let o = p.strategies.by_key("min_disp").unwrap();
    assert!(o.as_ref().is_none());
    let mut ws = ev.workspace();
    ev.respond(200.0, &mut ws).unwrap();
    let e = ev.minimizer(&ws, Objective::Displacement(0.3)).unwrap_err();
    assert!(
        matches!(e, strategies::MinimizeError::Singular { .. }),
        "{e}"
    );
}

#[test]
fn default_strategies_keep_the_json_keys() {
    let sc = scenarios::builtin("paper-ss").unwrap();
    let ev = Evaluator::new(&Layout::new(sc).unwrap(), EvaluatorOptions::default()).unwrap();
    let j = serde_json::to_value(ev.evaluate(70.0).unwrap()).unwrap();
    let mut keys: Vec<&String> = j["strategies"].as_object().unwrap().keys().collect();
    keys.sort();
    assert_eq!(keys, ["max", "paper", "passive"]);
}
