//! The error estimate against the true error, one definition for the examples
//! (`estimate_crossings`, `audit_defaults`) and the tests
//! (`tests/estimate_honesty.rs`, `tests/converged_defaults.rs`): the audit's
//! patch layouts, a mesh pinned to a count and order, the voltages' relative
//! difference, and each estimated quantity's estimate, true error and the
//! reference's own error. Each user takes the part it needs.

use acld::core::layout::{Kinematics, Layout, Method};
use acld::core::{scenarios, Scenario};
use acld::evaluate::{Evaluator, EvaluatorOptions, PointResult, VoltageOut};

/// The paper's three beams (embedded scenarios).
pub const BEAMS: [&str; 3] = ["paper-ss", "paper-clamped", "paper-cantilever"];

/// The audit's patch layouts (extents in xi): each beam's own patch, other
/// positions and lengths, two patches, short patches at either end, and 1 cm on
/// the 0.261 m beams.
pub const EXTENTS: [&[(f64, f64)]; 7] = [
    &[(0.05, 0.25)],
    &[(0.43, 0.61)],
    &[(0.137, 0.419)],
    &[(0.1, 0.3), (0.55, 0.8)],
    &[(0.005, 0.045)],
    &[(0.93, 0.99)],
    &[(0.5, 0.5 + 0.01 / 0.261)],
];

/// The embedded `beam` with patches at `ext`, on kinematics `k`.
pub fn scenario(beam: &str, ext: &[(f64, f64)], k: Kinematics) -> Scenario {
    let mut s = scenarios::builtin(beam)
        .unwrap()
        .with_patch_extents(ext)
        .unwrap();
    s.beam.kinematics = k;
    s
}

/// `s` on `n` elements of `order` at every frequency (the count pinned: it does
/// not follow the frequency even where it is the default's).
pub fn pinned(s: &Scenario, n: usize, order: usize) -> Scenario {
    let mut s = s.clone();
    s.discretization.method = Method::Elements;
    s.discretization.elements = n;
    s.discretization.order = order;
    s.discretization.follow_frequency = false;
    s
}

/// The evaluator of `s` without sound power: on its own discretization, or on
/// `fixed = (elements, order)` pinned; with the per-point estimate if asked.
pub fn evaluator(s: &Scenario, fixed: Option<(usize, usize)>, estimate: bool) -> Evaluator {
    let s = match fixed {
        Some((n, order)) => pinned(s, n, order),
        None => s.clone(),
    };
    let options = EvaluatorOptions {
        solver: None,
        sound_power: false,
    };
    let e = Evaluator::new(&Layout::new(s).unwrap(), options).unwrap();
    if estimate {
        e.with_estimate().unwrap()
    } else {
        e
    }
}

/// `|a - b| / |b|`.
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// `|a - b| / |b|` of the voltages as one complex vector.
pub fn rel_v(a: &[VoltageOut], b: &[VoltageOut]) -> f64 {
    let d: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x.re - y.re).powi(2) + (x.im - y.im).powi(2))
        .sum();
    let n: f64 = b.iter().map(|y| y.abs * y.abs).sum();
    (d / n).sqrt()
}

/// (quantity, estimate, true error, the reference's own error) of the passive
/// and max loss factors and the voltages at the max: `p` with its estimate, `r`
/// the reference and `r80` a finer one (40 and 80 elements of order 8).
pub fn estimate_and_truth(
    p: &PointResult,
    r: &PointResult,
    r80: &PointResult,
) -> Vec<(&'static str, f64, f64, f64)> {
    let e = p.estimate.as_ref().expect("an estimate on the default");
    let lf = |x: &PointResult| x.strategies.passive().loss_factor;
    let (pm, rm, rm80) = (p.max().unwrap(), r.max().unwrap(), r80.max().unwrap());
    vec![
        (
            "passive loss factor",
            e.passive_loss_factor,
            rel(lf(p), lf(r)),
            rel(lf(r80), lf(r)),
        ),
        (
            "max loss factor",
            e.max_loss_factor.unwrap(),
            rel(pm.loss_factor, rm.loss_factor),
            rel(rm80.loss_factor, rm.loss_factor),
        ),
        (
            "max voltages",
            e.max_voltages.unwrap(),
            rel_v(&pm.voltages, &rm.voltages),
            rel_v(&rm80.voltages, &rm.voltages),
        ),
    ]
}
