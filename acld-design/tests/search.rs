//! The global search against a brute-force grid, two seeds against each other on
//! the paper's problems, and the feasibility of every layout the space yields.

use acld_core::scenarios;
use acld_design::space::mirror;
use acld_design::{search, Coverage, Design, Objective, SearchOptions, Term};

fn design(name: &str, term: Term, count: usize, coverage: Coverage, vmax: Option<f64>) -> Design {
    let s = scenarios::builtin(name).unwrap().with_max_voltage(vmax);
    Design {
        scenario: s,
        count,
        coverage,
        min_length: 0.02,
        min_gap: 0.02,
        band_hz: (20.0, 400.0),
        points: 16,
        objective: Objective::single(term),
    }
}

#[test]
fn every_cube_point_is_a_feasible_layout_and_maps_back() {
    let mut rng = acld_testkit::Rng::new(7);
    for count in 1..=8 {
        for cov in [Coverage::fixed(0.4), Coverage { min: 0.2, max: 0.7 }] {
            let d = design("paper-ss", Term::KineticEnergy, count, cov, None);
            d.validate().unwrap();
            for _ in 0..200 {
                let u: Vec<f64> = (0..d.dim()).map(|_| rng.uniform()).collect();
                let e = d.extents(&u);
                d.check(&e)
                    .unwrap_or_else(|err| panic!("{count} {cov:?} {u:?}: {err}"));
                let back = d.point_of(&e).expect("in the space");
                let e2 = d.extents(&back);
                for (x, y) in e.iter().zip(&e2) {
                    assert!(
                        (x.0 - y.0).abs() < 1e-9 && (x.1 - y.1).abs() < 1e-9,
                        "{e:?} vs {e2:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn mirrored_layout_costs_the_same_on_the_symmetric_beam() {
    // An independent check of the cost path: the simply supported beam under a
    // uniform pressure is symmetric about mid-span.
    let layout = vec![(0.08, 0.21), (0.47, 0.74)];
    for term in [Term::KineticEnergy, Term::SoundPower] {
        for vmax in [None, Some(2.0)] {
            let d = design("paper-ss", term, 2, Coverage { min: 0.1, max: 0.6 }, vmax);
            let a = d.evaluate(&layout).unwrap().cost_db;
            let b = d.evaluate(&mirror(&layout)).unwrap().cost_db;
            assert!((a - b).abs() < 1e-6, "{term:?} {vmax:?}: {a} vs {b}");
        }
    }
}

#[test]
fn limits_only_raise_the_minimum_and_hold() {
    let layout = vec![(0.3, 0.7)];
    let free = design(
        "paper-ss",
        Term::KineticEnergy,
        1,
        Coverage::fixed(0.4),
        None,
    );
    let lim = design(
        "paper-ss",
        Term::KineticEnergy,
        1,
        Coverage::fixed(0.4),
        Some(1.0),
    );
    let zero = design(
        "paper-ss",
        Term::KineticEnergy,
        1,
        Coverage::fixed(0.4),
        Some(0.0),
    );
    let (f, l, z) = (
        free.evaluate(&layout).unwrap().cost_db,
        lim.evaluate(&layout).unwrap().cost_db,
        zero.evaluate(&layout).unwrap().cost_db,
    );
    assert!(f <= l + 1e-9 && l <= z + 1e-9, "free {f}, 1 V {l}, 0 V {z}");
}

#[test]
fn one_patch_search_agrees_with_a_brute_force_grid() {
    let d = design(
        "paper-cantilever",
        Term::KineticEnergy,
        1,
        Coverage { min: 0.1, max: 0.5 },
        Some(50.0),
    );
    let step = 0.025;
    let mut grid_best = (f64::INFINITY, 0.0, 0.0);
    let mut x = 0.0;
    while x <= 0.9 + 1e-12 {
        let mut len = 0.1;
        while len <= 0.5 + 1e-12 {
            if x + len <= 1.0 + 1e-12 {
                let c = d.evaluate(&[(x, (x + len).min(1.0))]).unwrap().cost_db;
                if c < grid_best.0 {
                    grid_best = (c, x, len);
                }
            }
            len += step;
        }
        x += step;
    }
    let r = search(&d, &[], &SearchOptions::default(), &|| {}).unwrap();
    let (s, e) = r.best.extents[0];
    assert!(
        r.best.cost_db <= grid_best.0 + 1e-9,
        "search {} worse than grid {:?}",
        r.best.cost_db,
        grid_best
    );
    assert!(
        (s - grid_best.1).abs() <= step && ((e - s) - grid_best.2).abs() <= step,
        "search at {s}-{e}, grid best at {:?}",
        grid_best
    );
    for c in &r.distinct {
        d.check(&c.extents).unwrap();
    }
}

#[test]
fn two_seeds_reach_the_same_optimum_on_the_paper_problems() {
    let problems = [
        design(
            "paper-ss",
            Term::KineticEnergy,
            1,
            Coverage { min: 0.1, max: 0.5 },
            None,
        ),
        design(
            "paper-clamped",
            Term::SoundPower,
            2,
            Coverage::fixed(0.4),
            Some(50.0),
        ),
        design(
            "paper-cantilever",
            Term::LossFactor,
            1,
            Coverage { min: 0.1, max: 0.5 },
            Some(50.0),
        ),
    ];
    for d in &problems {
        let run = |seed| {
            search(
                d,
                &[],
                &SearchOptions {
                    seed,
                    ..Default::default()
                },
                &|| {},
            )
            .unwrap()
        };
        let (a, b, a2) = (run(1), run(2), run(1));
        assert_eq!(a.best, a2.best, "the same seed gave another result");
        for r in [&a, &b] {
            for c in &r.distinct {
                d.check(&c.extents).unwrap();
            }
        }
        assert!(
            (a.best.cost_db - b.best.cost_db).abs() <= 0.2,
            "{} {}: seed 1 {:?} vs seed 2 {:?}",
            d.scenario.name,
            d.objective,
            a.best,
            b.best
        );
        eprintln!(
            "{} {}: seed 1 {:.4} dB at {:?} ({} evaluations), seed 2 {:.4} dB at {:?} ({} evaluations)",
            d.scenario.name, d.objective, a.best.cost_db, a.best.extents, a.evaluations, b.best.cost_db, b.best.extents, b.evaluations
        );
    }
}
