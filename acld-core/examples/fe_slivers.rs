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
use acld_core::layout::{Layout, Scenario};
use acld_testkit::slivers::{cantilever_root, clamped_end, gaps, layerwise, rel, split, summary};
use std::f64::consts::PI;

/// Passive loss factor, max loss factor, |V_k| at the maximum (NaN: no answer).
fn answers(s: &Scenario, n: usize) -> Vec<f64> {
    let m = FiniteElements::new(&Layout::new(s.clone()).unwrap(), n).unwrap();
    let w = 2.0 * PI * 140.0;
    let mut ws = m.workspace();
    if m.respond(w, &mut ws).is_err() {
        return vec![f64::NAN; 2 + s.patches.len()];
    }
    summary(&m.pencil(w, &mut ws))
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
    let mut gaps = gaps();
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
        ("two patches, layerwise", |g| layerwise(split(g))),
        ("clamped end", clamped_end),
        ("cantilever root", cantilever_root),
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
