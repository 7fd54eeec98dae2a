//! Patch-end slivers: for every gap from 0 to 0.1 (1, 2 and 5 per decade down to
//! 1e-12, and the window 5e-5 - 1e-4 just above the former merge tolerance), the
//! worst relative error of the passive and max loss factors and the voltages at the
//! maximum (140 Hz, order 8, 10 elements) against two references:
//!
//! - the mesh refined 4x (40 elements) at the same gap;
//! - for the two patches, a well-conditioned reference that has no sliver in it:
//!   the polynomial in the gap through the abutting patches (gap 0) and ten
//!   Chebyshev gaps in 0.01 - 0.05, where no element is shorter than 0.01 and the
//!   nodal basis is exact to `eps / g^3 <= 2e-10` (its own error, measured against
//!   the exact elements: a few 1e-9), at gaps up to 0.05 (0 printed above).
//!
//! `cargo run --release -p acld-core --example fe_slivers`

use acld_core::fe::FiniteElements;
use acld_core::layout::{Kinematics, Layout, Scenario};
use acld_core::{c64, scenarios, ControlProblem};
use nalgebra::{Complex, DMatrix, SymmetricEigen};
use std::f64::consts::PI;

/// The maximum loss factor over `[1, V]` (generalized eigenproblem) and its voltages.
fn max_loss(p: &ControlProblem) -> (f64, Vec<c64>) {
    let m = p.dissipation.nrows();
    let cx = |v: c64| Complex::new(v.re, v.im);
    let a = DMatrix::from_fn(m, m, |i, j| cx(p.dissipation[(i, j)]));
    let b = DMatrix::from_fn(m, m, |i, j| cx(p.reference[(i, j)]));
    let li = b.cholesky().expect("B > 0").l().try_inverse().expect("L");
    let c = &li * a * li.adjoint();
    let e = SymmetricEigen::new((&c + c.adjoint()) * Complex::new(0.5, 0.0));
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

/// Passive loss factor, max loss factor, |V_k| at the maximum (NaN: no answer).
fn answers(s: &Scenario, n: usize) -> Vec<f64> {
    let m = FiniteElements::new(&Layout::new(s.clone()).unwrap(), n).unwrap();
    let w = 2.0 * PI * 140.0;
    let mut ws = m.workspace();
    if m.respond(w, &mut ws).is_err() {
        return vec![f64::NAN; 2 + s.patches.len()];
    }
    let p = m.pencil(w, &mut ws);
    let (max, v) = max_loss(&p);
    let mut out = vec![p.loss_factor(&vec![c64::new(0.0, 0.0); v.len()]), max];
    out.extend(v.iter().map(|x| x.norm()));
    out
}

/// Worst relative error; NaN counts as 1 (a "singular" verdict).
fn rel(x: &[f64], r: &[f64]) -> f64 {
    x.iter()
        .zip(r)
        .map(|(x, r)| {
            let e = (x - r).abs() / r.abs();
            if e.is_nan() {
                1.0
            } else {
                e
            }
        })
        .fold(0.0, f64::max)
}

fn split(g: f64) -> Scenario {
    let mut s = scenarios::builtin("paper-ss").unwrap();
    let mut p2 = s.patches[0].clone();
    s.patches[0].end = 0.5;
    p2.start = 0.5 + g;
    s.patches.push(p2);
    s
}

fn neville(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let mut p = ys.to_vec();
    for k in 1..xs.len() {
        for i in 0..xs.len() - k {
            p[i] = ((x - xs[i + k]) * p[i] + (xs[i] - x) * p[i + 1]) / (xs[i] - xs[i + k]);
        }
    }
    p[0]
}

fn main() {
    let mut gaps = vec![0.0, 0.1, 5.1e-5, 6e-5, 8e-5];
    for k in 2..=12 {
        let d = 10f64.powi(-k);
        gaps.extend([d, 2.0 * d, 5.0 * d]);
    }
    gaps.sort_by(f64::total_cmp);
    // The well-conditioned reference of the two patches.
    let mut xs = vec![0.0];
    xs.extend((0..10).map(|k| 0.03 + 0.02 * (PI * (k as f64 + 0.5) / 10.0).cos()));
    let ys: Vec<Vec<f64>> = xs.iter().map(|&g| answers(&split(g), 10)).collect();
    let reference = |g: f64| -> Vec<f64> {
        (0..ys[0].len())
            .map(|c| neville(&xs, &ys.iter().map(|y| y[c]).collect::<Vec<_>>(), g))
            .collect()
    };
    type Case = (&'static str, fn(f64) -> Scenario);
    let cases: [Case; 4] = [
        ("two patches", split),
        ("two patches, layerwise", |g| {
            let mut s = split(g);
            s.beam.kinematics = Kinematics::Layerwise;
            s
        }),
        ("clamped end", |g| {
            let mut s = scenarios::builtin("paper-clamped").unwrap();
            s.patches[0].end = 1.0 - g;
            s
        }),
        ("cantilever root", |g| {
            let mut s = scenarios::builtin("paper-cantilever").unwrap();
            s.patches[0].start = g;
            s
        }),
    ];
    println!("gap        | two patches: vs 40 | vs reference | layerwise vs 40 | clamped end vs 40 | cantilever root vs 40");
    let mut worst = [0.0f64; 5];
    for &g in &gaps {
        let mut row = Vec::new();
        for (i, (_, at)) in cases.iter().enumerate() {
            let x = answers(&at(g), 10);
            row.push(rel(&x, &answers(&at(g), 40)));
            if i == 0 {
                // The polynomial interpolates on 0 - 0.05 only.
                row.push(if g <= 0.05 {
                    rel(&x, &reference(g))
                } else {
                    0.0
                });
            }
        }
        for (w, e) in worst.iter_mut().zip(&row) {
            *w = w.max(*e);
        }
        let cells: Vec<String> = row.iter().map(|e| format!("{e:.1e}")).collect();
        println!("{g:<10.1e} | {}", cells.join(" | "));
    }
    let cells: Vec<String> = worst.iter().map(|e| format!("{e:.1e}")).collect();
    println!("worst      | {}", cells.join(" | "));
}
