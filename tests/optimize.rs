//! Layout design: feasibility of the parametrization, mirror symmetry on the
//! symmetric simply supported beam, and the optimizer never losing to its start.
#![cfg(feature = "optimize")]

use acld::core::scenarios;
use acld::optimize::{self, Design, LayoutObjective};

fn design(objective: LayoutObjective, patches: usize, vmax: Option<f64>) -> Design {
    Design {
        scenario: scenarios::builtin("paper-ss").unwrap(),
        patches,
        coverage: 0.4,
        band: (20.0, 300.0),
        points: 12,
        objective,
        max_voltage: vmax,
    }
}

#[test]
fn every_parameter_is_a_feasible_layout() {
    let d = design(LayoutObjective::KineticEnergy, 3, None);
    let mut s = 1u64;
    for _ in 0..500 {
        let theta: Vec<f64> = (0..d.dim())
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 40.0
            })
            .collect();
        let e = d.extents(&theta);
        let total: f64 = e.iter().map(|(a, b)| b - a).sum();
        assert!((total - 0.4).abs() < 1e-12, "coverage {total}");
        assert!(e[0].0 >= 0.0 && e[e.len() - 1].1 <= 1.0);
        for w in e.windows(2) {
            assert!(w[1].0 > w[0].1, "overlap {e:?}");
        }
        assert!(d.scenario_at(&e).is_ok());
    }
}

#[test]
fn mirrored_layout_has_the_same_objective() {
    let layout = vec![(0.08, 0.21), (0.47, 0.74)];
    let m = optimize::mirror(&layout);
    for obj in [
        LayoutObjective::KineticEnergy,
        LayoutObjective::SoundPower,
        LayoutObjective::LossFactor,
    ] {
        for vmax in [None, Some(2.0)] {
            let d = design(obj, 2, vmax);
            let (a, b) = (d.cost_of(&layout), d.cost_of(&m));
            assert!(a.is_finite());
            assert!(
                (a - b).abs() <= 1e-9 * a.abs().max(1.0),
                "{obj:?} {vmax:?}: {a} vs mirror {b}"
            );
        }
    }
}

#[test]
fn optimizer_improves_and_respects_symmetry() {
    for obj in [LayoutObjective::KineticEnergy, LayoutObjective::SoundPower] {
        let d = design(obj, 2, Some(50.0));
        let start = d.uniform_start();
        let e0 = d.extents(&start);
        // The uniform start is symmetric about mid-span.
        for (x, y) in e0.iter().zip(optimize::mirror(&e0)) {
            assert!((x.0 - y.0).abs() < 1e-12 && (x.1 - y.1).abs() < 1e-12);
        }
        let r = optimize::optimize(&d, Some(start), 25, &|| {}).unwrap();
        assert!(
            r.best.2 <= r.start.2,
            "{obj:?}: best {} > start {}",
            r.best.2,
            r.start.2
        );
        // The reported cost is the layout's, and its mirror is as good.
        let again = d.cost_of(&r.best.1);
        assert!((again - r.best.2).abs() <= 1e-9 * again.abs().max(1.0));
        let mirrored = d.cost_of(&optimize::mirror(&r.best.1));
        assert!(
            (mirrored - r.best.2).abs() <= 1e-9 * mirrored.abs().max(1.0),
            "{obj:?}: {mirrored} vs {}",
            r.best.2
        );
    }
}
