//! The per-point error estimate (`estimated_error`, one element order lower on the
//! same mesh) against the true error (40 elements of order 8) over the points of
//! `examples/audit_defaults.rs`: the paper's three beams, the audit's layouts
//! (each beam's own patch, other positions and lengths, two patches, short
//! patches at either end, a 1 cm patch), both kinematics, its 31 held-out
//! frequencies from 1.07 Hz to 9973 Hz; and densely over 9.10-9.26 kHz on
//! paper-clamped with a patch at 0.05-0.25, where the lower order's error of the
//! max loss factor crosses the answer's and the max loss factor's own difference
//! fell to 0.012 of the true error.

use acld::core::layout::Kinematics;
use acld::core::Scenario;
use estimate::{estimate_and_truth, evaluator, scenario, BEAMS, EXTENTS};

#[path = "../examples/common/estimate.rs"]
mod estimate;

/// Checks the estimate at `freqs`; returns the points where the truth is known
/// and claimed: above 1e-8 (below it the references of order 8 spread by
/// rounding, and the estimate is not claimed: measured below the truth there at
/// 642.7 Hz on paper-clamped with two patches, 3e-9, and at 1.5 Hz on the
/// cantilever's 1 cm patch, 1.8e-9, both on the passive loss factor) and 10 times
/// the reference's own error; and the failures.
fn check(s: &Scenario, what: &str, freqs: &[f64], failures: &mut Vec<String>) -> usize {
    let d = evaluator(s, None, true);
    let (r, r80) = (
        evaluator(s, Some((40, 8)), false),
        evaluator(s, Some((80, 8)), false),
    );
    let mut known = 0;
    for &f in freqs {
        let (p, rp, rp80) = (
            d.evaluate(f).unwrap(),
            r.evaluate(f).unwrap(),
            r80.evaluate(f).unwrap(),
        );
        assert_eq!(p.estimate.as_ref().unwrap().method, "order-lower");
        for (q, est, truth, own) in estimate_and_truth(&p, &rp, &rp80) {
            if truth > 1e-8 && truth > 10.0 * own {
                known += 1;
                if est < truth {
                    failures.push(format!(
                        "{what} {f:.1} Hz: {q}: estimate {est:.2e} < true {truth:.2e}"
                    ));
                }
            }
        }
    }
    known
}

/// Over the audit's points the estimate is never below the true error.
#[test]
fn the_estimate_is_not_below_the_truth_over_the_audits_points() {
    let freqs: Vec<f64> = (0..31)
        .map(|i| 1.07 * (9973.0f64 / 1.07).powf(i as f64 / 30.0))
        .collect();
    let (mut known, mut failures) = (0, Vec::new());
    for beam in BEAMS {
        for ext in EXTENTS {
            for k in Kinematics::ALL {
                let what = format!("{beam} {ext:?} {k}");
                known += check(&scenario(beam, ext, k), &what, &freqs, &mut failures);
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // Measured: 226 points where the truth is known and above 1e-8.
    assert!(known > 150, "{known}");
}

/// Where the max loss factor's order-lower difference crosses zero (paper-clamped,
/// patch 0.05-0.25, 9.10-9.26 kHz, both kinematics; the answer's own error a
/// steady 1.3e-7 there): the estimate stays at or above the truth.
#[test]
fn the_estimate_is_not_below_the_truth_where_the_lower_order_crosses() {
    let freqs: Vec<f64> = (0..=40).map(|i| 9100.0 + 4.0 * i as f64).collect();
    let (mut known, mut failures) = (0, Vec::new());
    for k in Kinematics::ALL {
        let s = scenario("paper-clamped", &[(0.05, 0.25)], k);
        known += check(
            &s,
            &format!("paper-clamped 0.05-0.25 {k}"),
            &freqs,
            &mut failures,
        );
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(known > 200, "{known}");
}

/// Where the max loss factor's order-lower difference alone fell below the true
/// error in a dense scan (700 log-spaced frequencies from 3 to 11 kHz, every
/// layout above, both kinematics: 51 of 20507 points where the truth is known, at
/// 0.029 to 0.92 of it, every true error below 1.3e-7): the worst point of each
/// layout, by its index on that grid, and its neighbours.
#[test]
fn the_estimate_is_not_below_the_truth_where_the_difference_alone_was() {
    use Kinematics::{Layerwise, Paper};
    let grid = |i: usize| 3000.0 * (11_000.0f64 / 3000.0).powf(i as f64 / 699.0);
    let one_cm = (0.5, 0.5 + 0.01 / 0.261);
    let cases: [(&str, (f64, f64), Kinematics, usize); 19] = [
        ("paper-ss", (0.05, 0.25), Paper, 556),
        ("paper-ss", (0.05, 0.25), Layerwise, 557),
        ("paper-ss", (0.137, 0.419), Paper, 185),
        ("paper-ss", (0.137, 0.419), Layerwise, 510),
        ("paper-ss", (0.93, 0.99), Layerwise, 686),
        ("paper-ss", one_cm, Paper, 32),
        ("paper-ss", one_cm, Layerwise, 570),
        ("paper-clamped", (0.05, 0.25), Paper, 602),
        ("paper-clamped", (0.05, 0.25), Layerwise, 600),
        ("paper-clamped", (0.43, 0.61), Layerwise, 583),
        ("paper-clamped", (0.137, 0.419), Paper, 17),
        ("paper-clamped", (0.137, 0.419), Layerwise, 267),
        ("paper-clamped", (0.005, 0.045), Paper, 672),
        ("paper-clamped", (0.93, 0.99), Layerwise, 544),
        ("paper-cantilever", (0.43, 0.61), Paper, 695),
        ("paper-cantilever", (0.43, 0.61), Layerwise, 29),
        ("paper-cantilever", (0.005, 0.045), Layerwise, 642),
        ("paper-cantilever", (0.93, 0.99), Paper, 673),
        ("paper-cantilever", (0.93, 0.99), Layerwise, 507),
    ];
    let (mut known, mut failures) = (0, Vec::new());
    for (beam, ext, k, i) in cases {
        let freqs = [grid(i - 1), grid(i), grid(i + 1)];
        let what = format!("{beam} {ext:?} {k}");
        known += check(&scenario(beam, &[ext], k), &what, &freqs, &mut failures);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(known > 100, "{known}");
}
