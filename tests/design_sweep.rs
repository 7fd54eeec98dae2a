//! The layout design's cost values against the facade's sweep at the same layout:
//! at every band frequency the design's min-KE, min-power and maximum loss factor
//! (under the patches' limits) are those of a default sweep's `min_ke`, `min_power`
//! and `max` rows, on the same mesh the sweep takes there (the count follows the
//! frequency), and on the one given where a count is given.
#![cfg(all(feature = "design", feature = "multi"))]

use acld::core::{scenarios, Objective as Measure, Scenario};
use acld::design::{Coverage, Design, Objective};
use acld::evaluate::{Evaluator, EvaluatorOptions};
use acld::sweep;

/// Agreement of the two computations per term (KE, sound power, loss factor),
/// relative to its scale. The minima: the design's is the value of the quadratic
/// form at its minimizer, the sweep's the measure of the amplitudes at its voltages
/// (two patches at low frequency: 1.5e-10 of the passive level measured). The
/// loss factor: the same dual on the same pencil (measured equal). One mesh of 10
/// elements over the band differs from the sweep by 8.6e-10 to 5e-8 in the loss
/// factor on these layouts (the meshes below 10 are converged far inside the
/// 1e-4 target), which the loss factor's tolerance tells apart.
const TOL: [f64; 3] = [1e-9, 1e-9, 1e-12];

/// The band: on the paper's beams it takes 2, 3, 4 and 6 elements, its top just
/// below where 6 stop resolving (3.3 kHz on paper-ss), where a mesh differs most
/// from the top count's.
const BAND_HZ: (f64, f64) = (20.0, 3250.0);
const POINTS: usize = 14;

fn design(s: Scenario, extents: &[(f64, f64)], band_hz: (f64, f64), points: usize) -> Design {
    let d = Design {
        scenario: s,
        count: extents.len(),
        coverage: Coverage::fixed(extents.iter().map(|(a, b)| b - a).sum()),
        min_length: 0.02,
        min_gap: 0.02,
        band_hz,
        points,
        objective: Objective::parse("ke=1,sound-power=1,loss-factor=1").unwrap(),
    };
    d.validate().unwrap();
    d
}

/// Per band frequency: `[KE (J), sound power (W), loss factor]` of the facade's
/// sweep of the design's layout, each with its scale (the passive KE and sound
/// power: a minimum far below it is a difference of terms of that size, so it
/// agrees to round-off of the passive level; the loss factor itself), and the
/// element count of each point.
type Swept = Vec<[(f64, f64); 3]>;

fn swept(d: &Design, extents: &[(f64, f64)]) -> (Swept, Vec<usize>) {
    let layout = d.layout_at(extents).unwrap();
    let ev = Evaluator::new(
        &layout,
        EvaluatorOptions {
            solver: None,
            sound_power: true,
        },
    )
    .unwrap()
    .with_strategies(&[Measure::KineticEnergy, Measure::SoundPower])
    .unwrap();
    let freqs = d.frequencies();
    let linear = |db: f64| 1e-12 * 10f64.powf(db / 10.0);
    let rows = sweep::run(&ev, &freqs)
        .iter()
        .map(|r| {
            let get = |k: &str| {
                r.strategy(k)
                    .unwrap_or_else(|| panic!("{k} at {}", r.freq_hz))
            };
            let passive = get("passive");
            let eta = get("max").loss_factor;
            [
                (
                    linear(get("min_ke").kinetic_energy_db),
                    linear(passive.kinetic_energy_db),
                ),
                (
                    linear(get("min_power").sound_power_db.unwrap()),
                    linear(passive.sound_power_db.unwrap()),
                ),
                (eta, eta),
            ]
        })
        .collect();
    (rows, freqs.iter().map(|&f| ev.elements_at(f)).collect())
}

/// Per term, the largest difference relative to its scale over the band, and where.
fn worst(d: &Design, extents: &[(f64, f64)], sweep: &Swept) -> [(f64, String); 3] {
    let sp = d.spectrum(extents).unwrap();
    let mut worst: [(f64, String); 3] = Default::default();
    for (i, (v, w)) in sp.values.iter().zip(sweep).enumerate() {
        for t in 0..3 {
            let (value, scale) = w[t];
            let rel = (v[t] - value).abs() / scale.abs();
            if rel.is_nan() || rel > worst[t].0 {
                let f = sp.freqs_hz[i];
                worst[t] = (rel, format!("{f} Hz: {} vs {value}", v[t]));
            }
        }
    }
    worst
}

#[test]
fn the_design_cost_is_a_default_sweep_at_every_band_point() {
    let layouts: [&[(f64, f64)]; 2] = [&[(0.3, 0.7)], &[(0.1, 0.3), (0.6, 0.8)]];
    for name in ["paper-ss", "paper-cantilever"] {
        for extents in layouts {
            for vmax in [50.0, 0.01] {
                let s = scenarios::builtin(name)
                    .unwrap()
                    .with_max_voltage(Some(vmax));
                assert!(s.discretization.follows_frequency(), "{name}: the default");
                let d = design(s.clone(), extents, BAND_HZ, POINTS);
                let (sweep, counts) = swept(&d, extents);
                let mut levels = counts.clone();
                levels.dedup();
                assert!(
                    levels.len() >= 3,
                    "{name}: the band spans levels {levels:?}"
                );
                let what = format!("{name} {extents:?} {vmax} V");
                let within = |w: &[(f64, String); 3], case: &str| {
                    for (t, (rel, at)) in w.iter().enumerate() {
                        assert!(*rel <= TOL[t], "{what} {case} term {t}: {rel:.2e}, {at}");
                    }
                };
                let w = worst(&d, extents, &sweep);
                within(&w, "following");

                // The check tells the meshes apart: one mesh of the top count over
                // the band (what the design did) is not the sweep below the top.
                let mut pinned = s.clone();
                pinned.discretization.follow_frequency = false;
                let p = design(pinned.clone(), extents, BAND_HZ, POINTS);
                let w = worst(&p, extents, &sweep);
                assert!(
                    (0..3).any(|t| w[t].0 > 100.0 * TOL[t]),
                    "{what}: one mesh over the band within 100x the tolerance: {w:?}"
                );
                // ... and where the sweep keeps that count too, they agree.
                let (pinned_sweep, counts) = swept(&p, extents);
                assert!(counts.iter().all(|&n| n == pinned.discretization.elements));
                within(&worst(&p, extents, &pinned_sweep), "pinned");
            }
        }
    }
}

#[test]
fn the_cost_is_the_band_level_of_its_spectrum_in_sequence_and_in_parallel() {
    let s = scenarios::builtin("paper-ss")
        .unwrap()
        .with_max_voltage(Some(50.0));
    let extents = [(0.1, 0.3), (0.6, 0.8)];
    let d = design(s, &extents, (20.0, 1000.0), 40);
    let sp = d.spectrum(&extents).unwrap();
    let from_spectrum = d.levels(&sp);
    assert_eq!(d.evaluate(&extents).unwrap(), from_spectrum);
    assert_eq!(d.evaluate_sequential(&extents).unwrap(), from_spectrum);
}
