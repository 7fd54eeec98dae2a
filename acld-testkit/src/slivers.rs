//! Patch ends within a hair of each other or of a beam end (slivers of the
//! mesh): the layouts by their gap, the gaps, and the answers compared, for
//! acld-core's sliver test (`tests/fe_slivers.rs`) and its example
//! (`examples/fe_slivers.rs`).

use acld_core::layout::Kinematics;
use acld_core::{c64, scenarios, ControlProblem, Scenario};
use nalgebra::{Complex, DMatrix, SymmetricEigen};
use std::f64::consts::PI;

/// The maximum over `z = [1, V]` of `z^H A z / (2 pi z^H B z)` (the generalized
/// eigenproblem by Cholesky and a Hermitian eigen-decomposition, independent of
/// the crate's maximizers) and its voltages, for any number of patches.
pub fn max_loss(p: &ControlProblem) -> (f64, Vec<c64>) {
    let m = p.dissipation.nrows();
    let cx = |v: c64| Complex::new(v.re, v.im);
    let a = DMatrix::from_fn(m, m, |i, j| cx(p.dissipation[(i, j)]));
    let b = DMatrix::from_fn(m, m, |i, j| cx(p.reference[(i, j)]));
    let l = b.cholesky().expect("B > 0").l();
    let li = l.try_inverse().expect("L invertible");
    let c = &li * a * li.adjoint();
    let c = (&c + c.adjoint()) * Complex::new(0.5, 0.0);
    let e = SymmetricEigen::new(c);
    let k = (0..m)
        .max_by(|&i, &j| e.eigenvalues[i].total_cmp(&e.eigenvalues[j]))
        .unwrap();
    let z = li.adjoint() * e.eigenvectors.column(k);
    let v = (1..m)
        .map(|i| {
            let r = z[i] / z[0];
            c64::new(r.re, r.im)
        })
        .collect();
    (e.eigenvalues[k] / (2.0 * PI), v)
}

/// Passive loss factor, max loss factor ([`max_loss`]), then |V_k| at the maximum.
pub fn summary(p: &ControlProblem) -> Vec<f64> {
    let (max, v) = max_loss(p);
    let mut out = vec![p.loss_factor(&vec![c64::new(0.0, 0.0); v.len()]), max];
    out.extend(v.iter().map(|x| x.norm()));
    out
}

/// The worst `|x - r| / |r|` over the entries; equal entries are no error, and
/// a NaN on either side counts as 1 (a "singular" verdict, never skipped).
pub fn rel(x: &[f64], r: &[f64]) -> f64 {
    x.iter()
        .zip(r)
        .map(|(x, r)| {
            let e = if x == r { 0.0 } else { (x - r).abs() / r.abs() };
            if e.is_nan() {
                1.0
            } else {
                e
            }
        })
        .fold(0.0, f64::max)
}

/// paper-ss's patch split at xi 0.5 with a gap `g` (two patches).
pub fn split(g: f64) -> Scenario {
    let mut s = scenarios::builtin("paper-ss").unwrap();
    let mut p2 = s.patches[0].clone();
    s.patches[0].end = 0.5;
    p2.start = 0.5 + g;
    s.patches.push(p2);
    s
}

/// `s` on the layerwise kinematics.
pub fn layerwise(mut s: Scenario) -> Scenario {
    s.beam.kinematics = Kinematics::Layerwise;
    s
}

/// A patch ending `g` before the clamped right end (a sliver anchored at a support).
pub fn clamped_end(g: f64) -> Scenario {
    let mut s = scenarios::builtin("paper-clamped").unwrap();
    s.patches[0].end = 1.0 - g;
    s
}

/// The cantilever's patch starting `g` after the clamp.
pub fn cantilever_root(g: f64) -> Scenario {
    let mut s = scenarios::builtin("paper-cantilever").unwrap();
    s.patches[0].start = g;
    s
}

/// Every gap from 0 to 0.1: 1, 2 and 5 per decade down to 1e-12, and the window
/// just above the former merge tolerance (5e-5).
pub fn gaps() -> Vec<f64> {
    let mut g = vec![0.0, 0.1, 5.1e-5, 6e-5, 8e-5];
    for k in 2..=12 {
        let d = 10f64.powi(-k);
        g.extend([d, 2.0 * d, 5.0 * d]);
    }
    g
}
